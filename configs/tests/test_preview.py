"""The planning preview: ``plan_configuration`` and ``POST /api/v1/configurations/preview/`` answer
what a create would do — each node's light in order, the clashes, the errors by field — saving nothing."""

import pytest

from configs.models import Configuration, NodeConfiguration
from configs.services import create_configuration, plan_configuration
from vlp_site.trace.models import TraceEvent


def preview(client, **body):
    return client.post("/api/v1/configurations/preview/", {"testbed": "lab-a", **body}, format="json")


def create(client, **body):
    return client.post("/api/v1/configurations/", {"testbed": "lab-a", **body}, format="json")


def nothing_saved():
    return not Configuration.objects.exists() and not NodeConfiguration.objects.exists()


@pytest.mark.django_db
def test_the_preview_resolves_each_node_in_the_request_s_order_as_the_create_then_does(client_for, users, nodes):
    client = client_for(users["operator"])
    order = [nodes[2].dev_eui, nodes[0].dev_eui, nodes[1].dev_eui]
    request = {
        "modulation": "sin",
        "nodes": order,
        "frequency_hz": 500,
        "amplitude_pct": 60,
        "step": {"frequency_hz": 50, "phase_deg": 90},
    }
    answer = preview(client, **request)
    assert answer.status_code == 200, answer.content
    body = answer.json()
    assert body["valid"] is True and body["errors"] == {} and body["clashes"] == []
    planned = [
        (light["dev_eui"], light["frequency_hz"], light["amplitude_pct"], light["phase_deg"])
        for light in body["lights"]
    ]
    assert planned == [(order[0], 500, 60, 0), (order[1], 550, 60, 90), (order[2], 600, 60, 180)]
    assert body["lights"][1]["light"] == "sine 550 Hz, 60 %, 90°" and body["expected_completion_at"]
    assert nothing_saved() and not TraceEvent.objects.exists()
    rows = create(client, **request).json()["node_configurations"]
    assert [(r["dev_eui"], r["frequency_hz"], r["amplitude_pct"], r["phase_deg"]) for r in rows] == planned


@pytest.mark.django_db
def test_the_preview_names_clashes_with_other_nodes_and_inside_the_request(client_for, users, nodes):
    create_configuration(
        testbed=nodes[0].testbed,
        user=users["operator"],
        modulation="pwm",
        nodes=[nodes[0]],
        frequency_hz=300,
        duty_cycle_pct=50,
    )
    body = preview(
        client_for(users["operator"]),
        modulation="pwm",
        nodes=[nodes[1].dev_eui, nodes[2].dev_eui],
        frequency_hz=300,
        duty_cycle_pct=50,
    ).json()
    assert body["valid"] is False
    assert [light["clash"] for light in body["lights"]] == [f"node-1 ({nodes[0].dev_eui}), which already shows it"] * 2
    assert len(body["clashes"]) == 2 and len(body["errors"]["nodes"]) == 2
    assert "node-2" in body["clashes"][0] and "the same fingerprint as node-1" in body["clashes"][0]
    assert Configuration.objects.count() == 1
    inside = preview(
        client_for(users["operator"]),
        modulation="pwm",
        nodes=[nodes[1].dev_eui, nodes[2].dev_eui],
        frequency_hz=400,
        duty_cycle_pct=50,
    ).json()
    assert [light["clash"] for light in inside["lights"]] == ["", f"node-2 ({nodes[1].dev_eui}) in this request"]


@pytest.mark.django_db
def test_allowed_duplicates_are_still_named_but_valid(client_for, users, nodes):
    body = preview(
        client_for(users["operator"]),
        modulation="pwm",
        nodes=[n.dev_eui for n in nodes[:2]],
        frequency_hz=300,
        duty_cycle_pct=50,
        allow_duplicates=True,
    ).json()
    assert body["valid"] is True and len(body["clashes"]) == 1 and body["errors"] == {}


@pytest.mark.django_db
def test_errors_the_create_would_answer_in_a_400_come_by_field_with_the_planned_lights(client_for, users, nodes):
    client = client_for(users["operator"])
    request = {
        "modulation": "pwm",
        "nodes": [n.dev_eui for n in nodes],
        "frequency_hz": 99_990,
        "duty_cycle_pct": 50,
        "step": {"frequency_hz": 10},
    }
    body = preview(client, **request).json()
    refused = create(client, **request)
    assert refused.status_code == 400
    assert body["valid"] is False and body["errors"] == refused.json()
    assert "node-3" in body["errors"]["frequency_hz"][0]
    assert [bool(light["problem"]) for light in body["lights"]] == [False, False, True]
    assert body["lights"][2]["light"] == "" and body["lights"][2]["frequency_hz"] == 100_010
    assert nothing_saved()


@pytest.mark.django_db
def test_a_malformed_request_or_an_unknown_node_is_a_400_as_for_create(client_for, users, nodes):
    client = client_for(users["operator"])
    assert preview(client, modulation="pwm", nodes=[]).status_code == 400
    unknown = preview(client, modulation="pwm", nodes=["00000000000000aa"], frequency_hz=1, duty_cycle_pct=1)
    assert unknown.status_code == 400 and "00000000000000aa" in unknown.json()["nodes"][0]


@pytest.mark.django_db
def test_a_viewer_may_preview_a_non_member_may_not(client_for, users, nodes):
    request = {"modulation": "pwm", "nodes": [nodes[0].dev_eui], "frequency_hz": 1, "duty_cycle_pct": 1}
    assert preview(client_for(users["viewer"]), **request).status_code == 200
    assert create(client_for(users["viewer"]), **request).status_code == 403
    assert preview(client_for(users["outsider"]), **request).status_code == 400  # lab-a: 'does not exist'
    assert preview(client_for(None), **request).status_code in (401, 403)
    assert nothing_saved()


@pytest.mark.django_db
def test_plan_configuration_checks_the_request_s_shape_first(testbed, nodes):
    plan = plan_configuration(testbed=testbed, modulation="pwm", nodes=nodes, duty_cycle_pct=50)
    assert plan.lights == [] and plan.errors == {"frequency_hz": ["frequency_hz is required for pwm."]}
    assert not plan.ok and plan.expected_completion_at is None
