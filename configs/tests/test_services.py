import pytest

from configs import codec
from configs.choices import State
from configs.models import Configuration, NodeConfiguration
from configs.services import PlanningError, create_configuration, current_lights, lights_of
from nodes.models import Node
from vlp_site.trace.models import TraceEvent


def plan(testbed, user, nodes, **request):
    return create_configuration(testbed=testbed, user=user, nodes=nodes, **request)


def resolved(configuration):
    rows = configuration.node_configurations.order_by("position")
    return [(r.node.name, r.frequency_hz, r.duty_cycle_pct, r.amplitude_pct, r.phase_deg) for r in rows]


def test_a_single_node_gets_exactly_the_requested_light_and_its_payload(testbed, users, nodes):
    configuration = plan(testbed, users["operator"], nodes[:1], modulation="pwm", frequency_hz=200, duty_cycle_pct=50)
    row = configuration.node_configurations.get()
    assert (row.state, bytes(row.payload).hex()) == (State.QUEUED, "01000000c832")
    assert codec.decode_light(bytes(row.payload)) == codec.PwmLight(200, 50)


def test_node_i_gets_the_base_plus_i_steps_in_the_requested_order(testbed, users, nodes):
    order = [nodes[2], nodes[0], nodes[1]]
    configuration = plan(
        testbed,
        users["operator"],
        order,
        modulation="pwm",
        frequency_hz=100,
        duty_cycle_pct=20,
        step={"frequency_hz": 100, "duty_cycle_pct": 30},
    )
    assert resolved(configuration) == [
        ("node-3", 100, 20, None, None),
        ("node-1", 200, 50, None, None),
        ("node-2", 300, 80, None, None),
    ]
    assert configuration.node_order == [n.dev_eui for n in order]


def test_a_sine_steps_its_phase_and_defaults_it_to_zero(testbed, users, nodes):
    configuration = plan(
        testbed,
        users["operator"],
        nodes,
        modulation="sin",
        frequency_hz=1000,
        amplitude_pct=75,
        step={"phase_deg": 120},
    )
    assert [r[4] for r in resolved(configuration)] == [0, 120, 240]


def test_a_phase_that_would_wrap_is_an_error_not_silently_wrapped(testbed, users, nodes):
    with pytest.raises(PlanningError) as raised:
        plan(
            testbed,
            users["operator"],
            nodes,
            modulation="sin",
            frequency_hz=1000,
            amplitude_pct=75,
            phase_deg=200,
            step={"phase_deg": 100},
        )
    assert "phase_deg" in raised.value.errors
    assert "node-3" in " ".join(raised.value.errors["phase_deg"])
    assert not Configuration.objects.exists()


@pytest.mark.parametrize(
    ("request_", "field"),
    [
        ({"modulation": "pwm", "frequency_hz": 100_001, "duty_cycle_pct": 50}, "frequency_hz"),
        ({"modulation": "pwm", "frequency_hz": 0, "duty_cycle_pct": 50}, "frequency_hz"),
        ({"modulation": "pwm", "frequency_hz": 100, "duty_cycle_pct": 101}, "duty_cycle_pct"),
        ({"modulation": "sin", "frequency_hz": 10_001, "amplitude_pct": 50}, "frequency_hz"),
        ({"modulation": "sin", "frequency_hz": 100, "amplitude_pct": -1}, "amplitude_pct"),
        ({"modulation": "pwm", "duty_cycle_pct": 50}, "frequency_hz"),
        ({"modulation": "pwm", "frequency_hz": 100}, "duty_cycle_pct"),
        ({"modulation": "sin", "frequency_hz": 100, "amplitude_pct": 50, "duty_cycle_pct": 5}, "duty_cycle_pct"),
        ({"modulation": "pwm", "frequency_hz": 100, "duty_cycle_pct": 5, "step": {"phase_deg": 1}}, "step"),
        ({"modulation": "strobe"}, "modulation"),
    ],
)
def test_it_refuses_parameters_outside_the_ranges_naming_the_field(testbed, users, nodes, request_, field):
    with pytest.raises(PlanningError) as raised:
        plan(testbed, users["operator"], nodes[:1], **request_)
    assert field in raised.value.errors


def test_all_or_nothing_one_node_out_of_range_saves_no_node(testbed, users, nodes):
    with pytest.raises(PlanningError):
        plan(
            testbed,
            users["operator"],
            nodes,
            modulation="pwm",
            frequency_hz=99_000,
            duty_cycle_pct=50,
            step={"frequency_hz": 1000},
        )
    assert not NodeConfiguration.objects.exists()
    # Only the refusal is traced (test_rejected_trace.py), nothing of a configuration.
    assert list(TraceEvent.objects.values_list("kind", flat=True)) == ["configuration.rejected"]


def test_a_disabled_node_is_refused(testbed, users, nodes):
    Node.objects.filter(pk=nodes[1].pk).update(enabled=False)
    nodes[1].refresh_from_db()
    with pytest.raises(PlanningError) as raised:
        plan(testbed, users["operator"], nodes, modulation="off")
    assert "disabled" in raised.value.errors["nodes"][0]


def test_a_node_of_another_testbed_is_refused(testbed, other_testbed, users, nodes):
    foreign = Node.objects.create(testbed=other_testbed, name="far", dev_eui="00000000000000ff")
    with pytest.raises(PlanningError) as raised:
        plan(testbed, users["operator"], [nodes[0], foreign], modulation="off")
    assert "far" in raised.value.errors["nodes"][0]


def test_a_node_listed_twice_is_refused(testbed, users, nodes):
    with pytest.raises(PlanningError):
        plan(testbed, users["operator"], [nodes[0], nodes[0]], modulation="off")


def test_two_nodes_of_one_request_may_not_share_a_fingerprint(testbed, users, nodes):
    with pytest.raises(PlanningError) as raised:
        plan(testbed, users["operator"], nodes[:2], modulation="pwm", frequency_hz=200, duty_cycle_pct=50)
    message = raised.value.errors["nodes"][0]
    assert "node-1" in message and "node-2" in message


def test_a_fingerprint_already_shown_by_another_node_is_refused_naming_both(testbed, users, nodes):
    first = plan(testbed, users["operator"], nodes[:1], modulation="pwm", frequency_hz=200, duty_cycle_pct=50)
    first.node_configurations.update(state=State.APPLIED)
    with pytest.raises(PlanningError) as raised:
        plan(testbed, users["operator"], nodes[1:2], modulation="pwm", frequency_hz=200, duty_cycle_pct=50)
    message = raised.value.errors["nodes"][0]
    assert "node-2" in message and "node-1" in message and "already shows it" in message


def test_duplicates_are_accepted_when_the_request_allows_them(testbed, users, nodes):
    configuration = plan(
        testbed, users["operator"], nodes, modulation="pwm", frequency_hz=200, duty_cycle_pct=50, allow_duplicates=True
    )
    assert configuration.node_configurations.count() == 3


def test_a_node_may_be_given_its_own_current_light_again(testbed, users, nodes):
    first = plan(testbed, users["operator"], nodes[:1], modulation="pwm", frequency_hz=200, duty_cycle_pct=50)
    first.node_configurations.update(state=State.APPLIED)
    again = plan(testbed, users["operator"], nodes[:1], modulation="pwm", frequency_hz=200, duty_cycle_pct=50)
    assert resolved(again) == [("node-1", 200, 50, None, None)]
    assert again.node_configurations.get().state == State.QUEUED
    # Only the node itself is exempt: another node still may not take that light.
    with pytest.raises(PlanningError):
        plan(testbed, users["operator"], nodes[1:2], modulation="pwm", frequency_hz=200, duty_cycle_pct=50)


def test_a_failed_configuration_does_not_hold_a_fingerprint(testbed, users, nodes):
    first = plan(testbed, users["operator"], nodes[:1], modulation="pwm", frequency_hz=200, duty_cycle_pct=50)
    first.node_configurations.update(state=State.FAILED, reason="no report from node")
    second = plan(testbed, users["operator"], nodes[1:2], modulation="pwm", frequency_hz=200, duty_cycle_pct=50)
    assert resolved(second) == [("node-2", 200, 50, None, None)]


def test_a_failed_configuration_leaves_the_previous_light_holding_its_fingerprint(testbed, users, nodes):
    # The node keeps its previous light when a configuration fails (wire protocol, "Errors").
    applied = plan(testbed, users["operator"], nodes[:1], modulation="pwm", frequency_hz=200, duty_cycle_pct=50)
    applied.node_configurations.update(state=State.APPLIED)
    failed = plan(testbed, users["operator"], nodes[:1], modulation="pwm", frequency_hz=300, duty_cycle_pct=50)
    failed.node_configurations.update(state=State.FAILED, reason="bad length")
    with pytest.raises(PlanningError) as raised:
        plan(testbed, users["operator"], nodes[1:2], modulation="pwm", frequency_hz=200, duty_cycle_pct=50)
    assert "node-1" in raised.value.errors["nodes"][0]
    taken = plan(testbed, users["operator"], nodes[1:2], modulation="pwm", frequency_hz=300, duty_cycle_pct=50)
    assert resolved(taken) == [("node-2", 300, 50, None, None)]  # the failed 300 Hz holds nothing


def test_several_nodes_may_be_off_together(testbed, users, nodes):
    assert plan(testbed, users["operator"], nodes, modulation="off").node_configurations.count() == 3


def test_the_current_light_is_the_latest_applied_configuration(testbed, users, nodes):
    older = plan(testbed, users["operator"], nodes[:1], modulation="pwm", frequency_hz=200, duty_cycle_pct=50)
    newer = plan(testbed, users["operator"], nodes[:1], modulation="pwm", frequency_hz=300, duty_cycle_pct=50)
    pending = plan(testbed, users["operator"], nodes[:1], modulation="pwm", frequency_hz=400, duty_cycle_pct=50)
    older.node_configurations.update(state=State.APPLIED)
    newer.node_configurations.update(state=State.APPLIED)
    assert pending.node_configurations.get().state == State.QUEUED
    assert current_lights(testbed)[nodes[0].pk].frequency_hz == 300


def test_creating_a_configuration_emits_one_trace_event_naming_the_lights(testbed, users, nodes):
    plan(
        testbed,
        users["operator"],
        nodes,
        modulation="pwm",
        frequency_hz=100,
        duty_cycle_pct=50,
        step={"frequency_hz": 50},
    )
    event = TraceEvent.objects.get(kind="configuration.created")
    assert "node-2: PWM 150 Hz, 50 %" in event.message and event.actor == users["operator"]


def test_lights_of_gives_each_node_its_current_light_and_the_one_on_its_way(testbed, users, nodes):
    first = create_configuration(
        testbed=testbed,
        user=users["operator"],
        modulation="pwm",
        nodes=nodes[:2],
        frequency_hz=200,
        duty_cycle_pct=50,
        step={"frequency_hz": 100},
    )
    NodeConfiguration.objects.filter(pk__in=[row.pk for row in first.saved_rows]).update(state="applied")
    second = create_configuration(
        testbed=testbed, user=users["operator"], modulation="pwm", nodes=[nodes[0]], frequency_hz=400, duty_cycle_pct=50
    )
    failed = create_configuration(
        testbed=testbed, user=users["operator"], modulation="pwm", nodes=[nodes[1]], frequency_hz=500, duty_cycle_pct=50
    )
    NodeConfiguration.objects.filter(pk=failed.saved_rows[0].pk).update(state="failed", reason="no report from node")
    lights = lights_of(Node.objects.filter(testbed=testbed))
    assert lights[nodes[0].pk].current.id == first.saved_rows[0].pk
    assert lights[nodes[0].pk].pending.id == second.saved_rows[0].pk
    assert lights[nodes[1].pk].current.frequency_hz == 300 and lights[nodes[1].pk].pending is None
    assert lights[nodes[2].pk].current is None and lights[nodes[2].pk].pending is None
