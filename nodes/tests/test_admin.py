"""The Django admin keeps the inventory: list, search, add through the services, history read-only."""

import pytest

from configs.services import create_configuration
from nodes.models import Node
from vlp_site.trace.models import TraceEvent


@pytest.fixture
def admin_client_(client, users):
    users["staff"].is_superuser = True
    users["staff"].save()
    client.force_login(users["staff"])
    return client


def test_the_node_list_shows_testbed_dev_eui_enabled_and_last_seen(admin_client_, nodes):
    page = admin_client_.get("/admin/nodes/node/").content.decode()
    for text in ("Lab A", "70b3d57ed0000001", "Enabled", "Last seen at"):
        assert text in page


def test_the_node_list_searches_by_dev_eui(admin_client_, nodes):
    page = admin_client_.get("/admin/nodes/node/?q=ed0000002").content.decode()
    assert "node-2" in page and "node-1" not in page


def test_adding_a_node_in_the_admin_normalises_the_dev_eui_and_traces_it(admin_client_, testbed):
    response = admin_client_.post(
        "/admin/nodes/node/add/",
        {
            "testbed": testbed.pk,
            "name": "from-admin",
            "dev_eui": "70-B3-D5-7E-D0-00-00-42",
            "join_eui": "",
            "description": "",
            "enabled": "on",
            "x": "",
            "y": "",
            "z": "",
            "configurations-TOTAL_FORMS": "0",
            "configurations-INITIAL_FORMS": "0",
        },
    )
    assert response.status_code == 302, response.content.decode()[:2000]
    assert Node.objects.get(name="from-admin").dev_eui == "70b3d57ed0000042"
    assert TraceEvent.objects.filter(kind="node.added", actor__username="staff").exists()


def test_a_nodes_page_shows_its_configuration_history_read_only(admin_client_, testbed, nodes, users):
    create_configuration(
        testbed=testbed, user=users["operator"], modulation="pwm", nodes=nodes[:1], frequency_hz=250, duty_cycle_pct=40
    )
    page = admin_client_.get(f"/admin/nodes/node/{nodes[0].pk}/change/").content.decode()
    assert "configuration history" in page.lower() and "PWM 250 Hz, 40 %" in page
    assert 'name="configurations-0-state"' not in page  # shown, not editable


def test_configurations_are_read_only_in_the_admin(admin_client_, testbed, nodes, users):
    configuration = create_configuration(testbed=testbed, user=users["operator"], modulation="off", nodes=nodes[:1])
    assert admin_client_.get("/admin/configs/configuration/").status_code == 200
    assert admin_client_.get("/admin/configs/configuration/add/").status_code == 403
    page = admin_client_.get(f"/admin/configs/configuration/{configuration.pk}/change/").content.decode()
    assert 'name="_save"' not in page
    assert admin_client_.post(f"/admin/configs/configuration/{configuration.pk}/change/", {}).status_code == 403


def test_a_testbed_page_lists_its_members_inline(admin_client_, testbed, users):
    page = admin_client_.get(f"/admin/nodes/testbed/{testbed.pk}/change/").content.decode()
    assert 'name="memberships-TOTAL_FORMS" value="3"' in page and "operator" in page
