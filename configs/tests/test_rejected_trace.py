"""A configuration the platform refuses appears in the trace with its reasons (thesis 5.6)."""

import pytest

from configs.models import Configuration
from configs.services import PlanningError, create_configuration
from vlp_site.trace.models import TraceEvent

pytestmark = pytest.mark.django_db


def test_a_refused_configuration_is_traced_as_a_warning_with_every_error(testbed, users, nodes):
    with pytest.raises(PlanningError) as raised:
        create_configuration(
            testbed=testbed,
            user=users["operator"],
            modulation="pwm",
            nodes=nodes,
            frequency_hz=100_001,
            duty_cycle_pct=101,
        )
    assert not Configuration.objects.exists()
    event = TraceEvent.objects.get(kind="configuration.rejected")
    assert event.testbed == testbed and event.level == "warning" and event.actor == users["operator"]
    assert event.data["errors"] == raised.value.errors
    assert event.data["nodes"] == [node.dev_eui for node in nodes] and event.data["modulation"] == "pwm"
    more = sum(len(messages) for messages in raised.value.errors.values()) - 1
    assert more >= 1 and event.message.endswith(f"(and {more} more)")
    assert event.message.startswith("Configuration rejected (pwm, 3 node(s)): ")


def test_a_duplicate_fingerprint_refused_under_the_lock_is_traced_too(testbed, users, nodes):
    request = {"modulation": "pwm", "nodes": nodes[:1], "frequency_hz": 200, "duty_cycle_pct": 50}
    create_configuration(testbed=testbed, user=users["operator"], **request)
    with pytest.raises(PlanningError):
        create_configuration(testbed=testbed, user=users["operator"], **{**request, "nodes": nodes[1:2]})
    [event] = TraceEvent.objects.filter(kind="configuration.rejected")
    assert "same fingerprint" in event.message
    assert Configuration.objects.count() == 1  # the refused one left nothing behind but its event


def test_an_accepted_configuration_is_not_traced_as_rejected(testbed, users, nodes):
    create_configuration(
        testbed=testbed, user=users["operator"], modulation="pwm", nodes=nodes[:1], frequency_hz=200, duty_cycle_pct=50
    )
    assert not TraceEvent.objects.filter(kind="configuration.rejected").exists()


def test_the_api_refusal_is_traced_and_still_answers_400(testbed, users, nodes, client_for):
    answer = client_for(users["operator"]).post(
        "/api/v1/configurations/",
        {
            "testbed": testbed.slug,
            "modulation": "pwm",
            "nodes": [nodes[0].dev_eui],
            "frequency_hz": 0,
            "duty_cycle_pct": 50,
        },
        format="json",
    )
    assert answer.status_code == 400 and "frequency_hz" in answer.json()
    assert TraceEvent.objects.filter(kind="configuration.rejected", testbed=testbed).count() == 1
