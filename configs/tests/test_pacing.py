"""Class C downlinks of a testbed are paced by its gateway's duty cycle."""

import datetime as dt

import pytest
from django.utils import timezone

from configs import pacing
from configs.choices import State
from configs.models import NodeConfiguration
from configs.services import PlanningError, create_configuration
from nodes.models import Node

SF12_PWM_MS = 1318.912  # a 6-byte PWM payload at EU868 DR0 (19 bytes on air, no CRC)


@pytest.fixture
def many_nodes(testbed):
    return [Node.objects.create(testbed=testbed, name=f"n{i:03}", dev_eui=f"{i + 1:016x}") for i in range(100)]


def configure(testbed, user, nodes, **extra):
    return create_configuration(
        testbed=testbed,
        user=user,
        modulation="pwm",
        nodes=nodes,
        frequency_hz=100,
        duty_cycle_pct=50,
        step={"frequency_hz": 10},
        **extra,
    )


def rows_of(configuration):
    return list(configuration.node_configurations.order_by("position"))


def test_a_100_node_configuration_is_spread_over_the_duty_cycle_not_dumped(testbed, users, many_nodes):
    before = timezone.now()
    rows = rows_of(configure(testbed, users["operator"], many_nodes))
    assert rows[0].expected_send_at >= before
    assert rows[0].expected_send_at - before < dt.timedelta(seconds=1)
    gaps = [(b.expected_send_at - a.expected_send_at).total_seconds() for a, b in zip(rows, rows[1:], strict=False)]
    # 10 % duty cycle: each 1.319 s downlink keeps the gateway silent for 9 times as long.
    assert min(gaps) == pytest.approx(SF12_PWM_MS / 0.10 / 1000 + 0.05, abs=0.002)
    assert rows[-1].expected_send_at - rows[0].expected_send_at > dt.timedelta(minutes=21)
    assert all(row.airtime_ms == pytest.approx(SF12_PWM_MS) for row in rows)


def test_a_second_configuration_waits_for_the_first_to_be_through(testbed, users, nodes, many_nodes):
    first = rows_of(configure(testbed, users["operator"], many_nodes[:3]))
    second = rows_of(configure(testbed, users["operator"], nodes, allow_duplicates=True))
    assert second[0].expected_send_at == pytest.approx(
        first[-1].expected_send_at + pacing.spacing(testbed, first[-1].airtime_ms)
    )


def test_without_a_duty_cycle_rule_downlinks_are_only_kept_apart_by_their_air_time(testbed, users, many_nodes):
    testbed.region, testbed.rx2_data_rate = "US915", 13
    testbed.save()
    rows = rows_of(configure(testbed, users["operator"], many_nodes[:10]))
    gap = (rows[1].expected_send_at - rows[0].expected_send_at).total_seconds()
    assert gap == pytest.approx(rows[0].airtime_ms / 1000 + 0.05, abs=0.002)
    assert rows[0].airtime_ms < 20


def test_the_gateway_is_free_again_when_the_pending_rows_of_a_testbed_were_cancelled(testbed, users, many_nodes):
    configuration = configure(testbed, users["operator"], many_nodes[:5])
    configuration.node_configurations.update(state=State.FAILED, reason="cancelled by test")
    assert pacing.gateway_free_at(testbed) is None


def test_another_testbeds_schedule_does_not_delay_this_one(testbed, other_testbed, users, many_nodes):
    configure(testbed, users["operator"], many_nodes[:20])
    assert pacing.gateway_free_at(other_testbed) is None


def test_expected_completion_is_the_end_of_the_last_downlink(testbed, users, many_nodes):
    rows = rows_of(configure(testbed, users["operator"], many_nodes[:4]))
    end = pacing.expected_completion(rows)
    assert end == rows[-1].expected_send_at + dt.timedelta(milliseconds=SF12_PWM_MS)


def test_a_payload_longer_than_the_data_rate_allows_is_refused(testbed):
    pacing.check_payload_size(testbed, 51)
    with pytest.raises(pacing.PayloadTooLarge, match="52-byte payload exceeds the 51-byte maximum of EU868 DR0"):
        pacing.check_payload_size(testbed, 52)
    testbed.rx2_data_rate = 3
    pacing.check_payload_size(testbed, 115)
    with pytest.raises(pacing.PayloadTooLarge):
        pacing.check_payload_size(testbed, 116)


def test_a_testbed_whose_data_rate_its_region_lacks_cannot_be_configured(testbed, users, nodes):
    testbed.rx2_data_rate = 7  # EU868 DR7 is FSK
    testbed.save()
    with pytest.raises(PlanningError, match="DR7 is not a LoRa downlink data rate of EU868"):
        configure(testbed, users["operator"], nodes)
    assert not NodeConfiguration.objects.exists()


@pytest.mark.django_db(transaction=True)  # two connections, each in its own transaction
def test_planners_of_one_testbed_take_turns_on_its_schedule_lock(testbed):
    import threading
    import time

    from django.db import connection, connections, transaction

    if not connection.features.has_select_for_update:
        pytest.skip("SQLite has no row locks; its write transactions take turns instead")
    locked, acquired_at = threading.Event(), []

    def second_planner():
        locked.wait(5)
        try:
            with transaction.atomic():
                pacing.lock_schedule(testbed)
                acquired_at.append(time.monotonic())
        finally:
            connections.close_all()

    other = threading.Thread(target=second_planner)
    other.start()
    with transaction.atomic():
        pacing.lock_schedule(testbed)
        locked.set()
        time.sleep(0.3)  # the other planner waits for this transaction
        released_at = time.monotonic()
    other.join(5)
    assert acquired_at and acquired_at[0] >= released_at
