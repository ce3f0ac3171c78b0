"""Deleting a node retires it and keeps its history; only an explicit purge erases it."""

import pytest
from django.db.models import ProtectedError

from configs.choices import State
from configs.models import NodeConfiguration
from configs.services import create_configuration
from nodes.models import Node
from vlp_site.trace.models import TraceEvent


def pwm(node, frequency_hz, duty_cycle_pct):
    return {
        "testbed": "lab-a",
        "modulation": "pwm",
        "nodes": [node.dev_eui],
        "frequency_hz": frequency_hz,
        "duty_cycle_pct": duty_cycle_pct,
    }


@pytest.fixture
def history(testbed, users, nodes):
    configuration = create_configuration(
        testbed=testbed, user=users["operator"], modulation="pwm", nodes=nodes, frequency_hz=500, duty_cycle_pct=20,
        step={"frequency_hz": 100},
    )
    configuration.node_configurations.filter(node=nodes[0]).update(state=State.APPLIED)
    return configuration


def test_deleting_a_node_through_the_api_retires_it_with_its_history(manager_client, nodes, history):
    node = nodes[0]
    assert manager_client.delete(f"/api/v1/nodes/{node.dev_eui}/").status_code == 204
    node.refresh_from_db()
    assert node.retired_at is not None
    assert NodeConfiguration.objects.filter(node=node).count() == 1
    assert history.node_configurations.count() == 3  # the configuration keeps every node's row
    page = manager_client.get(f"/api/v1/nodes/{node.dev_eui}/configurations/").json()
    assert page["count"] == 1 and page["results"][0]["state"] == "applied"


def test_a_retired_node_is_out_of_lists_lights_and_plans(manager_client, client_for, users, testbed, nodes, history):
    manager_client.delete(f"/api/v1/nodes/{nodes[1].dev_eui}/")
    listed = [n["name"] for n in manager_client.get("/api/v1/nodes/").json()["results"]]
    assert listed == ["node-1", "node-3"]
    retired = manager_client.get("/api/v1/nodes/?retired=true").json()["results"]
    assert [n["name"] for n in retired] == ["node-2"] and retired[0]["retired_at"]
    lights = manager_client.get("/api/v1/testbeds/lab-a/lights/").json()["results"]
    assert "node-2" not in [row["name"] for row in lights]
    body = pwm(nodes[1], 900, 5)
    refused = client_for(users["operator"]).post("/api/v1/configurations/", body, format="json")
    assert refused.status_code == 400 and "retired" in str(refused.json())


def test_a_retired_nodes_unfinished_configurations_fail_with_the_reason(manager_client, nodes, history):
    manager_client.delete(f"/api/v1/nodes/{nodes[2].dev_eui}/")
    row = NodeConfiguration.objects.get(node=nodes[2])
    assert (row.state, row.reason) == (State.FAILED, "the node was retired")


def test_a_retired_node_frees_its_fingerprint(manager_client, client_for, users, nodes, history):
    manager_client.delete(f"/api/v1/nodes/{nodes[0].dev_eui}/")  # it showed PWM 500 Hz, 20 %
    body = pwm(nodes[1], 500, 20)
    assert client_for(users["operator"]).post("/api/v1/configurations/", body, format="json").status_code == 201


def test_a_purge_erases_the_node_and_its_history_and_says_so(manager_client, nodes, history):
    node = nodes[0]
    response = manager_client.delete(f"/api/v1/nodes/{node.dev_eui}/?purge=true")
    assert response.status_code == 204
    assert not Node.objects.filter(pk=node.pk).exists()
    assert not NodeConfiguration.objects.filter(node_id=node.pk).exists()
    event = TraceEvent.objects.get(kind="node.purged")
    assert event.data["history_rows"] == 1 and event.actor.username == "manager"


def test_a_retired_node_can_be_purged_and_its_dev_eui_used_again(manager_client, nodes, history):
    node = nodes[0]
    manager_client.delete(f"/api/v1/nodes/{node.dev_eui}/")
    again = {"testbed": "lab-a", "name": "new-1", "dev_eui": node.dev_eui}
    taken = manager_client.post("/api/v1/nodes/", again, format="json")
    assert taken.status_code == 400 and "retired node node-1" in taken.json()["dev_eui"][0]
    assert manager_client.delete(f"/api/v1/nodes/{node.dev_eui}/?purge=true").status_code == 204
    assert manager_client.post("/api/v1/nodes/", again, format="json").status_code == 201


def test_an_operator_can_neither_retire_nor_purge(client_for, users, nodes):
    assert client_for(users["operator"]).delete(f"/api/v1/nodes/{nodes[0].dev_eui}/?purge=true").status_code == 403
    assert Node.objects.get(pk=nodes[0].pk).retired_at is None


def test_a_bad_purge_value_is_a_field_error(manager_client, nodes):
    assert manager_client.delete(f"/api/v1/nodes/{nodes[0].dev_eui}/?purge=yes").status_code == 400
    assert Node.objects.get(pk=nodes[0].pk).retired_at is None


def test_the_database_refuses_to_drop_history_with_a_plain_delete(nodes, history):
    with pytest.raises(ProtectedError):
        Node.objects.filter(pk=nodes[0].pk).delete()


def test_a_retired_nodes_uplinks_change_nothing(nodes, history, manager_client):
    from nodes.tests.test_listener import alive_payload, up
    from nodes.uplinks import handle_message

    manager_client.delete(f"/api/v1/nodes/{nodes[0].dev_eui}/")
    assert handle_message(*up(nodes[0], 1, alive_payload())).status == "unknown_device"
    assert Node.objects.get(pk=nodes[0].pk).battery_mv is None


def test_another_testbeds_dev_eui_is_refused_without_saying_whose(client_for, users, other_testbed, testbed):
    Node.objects.create(testbed=other_testbed, name="theirs", dev_eui="70b3d57ed00000ff")
    body = {"testbed": "lab-a", "name": "mine", "dev_eui": "70-B3-D5-7E-D0-00-00-FF"}
    response = client_for(users["manager"]).post("/api/v1/nodes/", body, format="json")
    assert response.status_code == 400
    message = response.json()["dev_eui"][0]
    assert message == "This DevEUI cannot be used here."
    assert "exist" not in message and "theirs" not in message and "Lab B" not in message


def test_retiring_deletes_the_device_from_the_virtual_network_servers_registry(manager_client, nodes, virtual_registry):
    manager_client.delete(f"/api/v1/nodes/{nodes[0].dev_eui}/")
    assert virtual_registry == [(f"vlp-virtual/devices/{nodes[0].dev_eui}", b"", 1, True)]
