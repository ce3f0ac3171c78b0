"""What the listener does to node configurations: txack → sent, report → applied/failed, errors, timeouts."""

import base64
import datetime as dt
import json
import uuid

import pytest
from chirpstack_api import integration
from django.utils import timezone
from google.protobuf import json_format

from configs import codec, delivery, uplinks
from configs.choices import State
from configs.models import NodeConfiguration
from configs.services import create_configuration
from nodes.uplinks import handle_message
from vlp_site.trace.models import TraceEvent


def published(configuration, position=0) -> NodeConfiguration:
    row = configuration.node_configurations.select_related("node").get(position=position)
    NodeConfiguration.objects.filter(pk=row.pk).update(state=State.PUBLISHED, published_at=timezone.now())
    row.refresh_from_db()
    return row


def send(row, kind, message):
    message.device_info.CopyFrom(integration.DeviceInfo(application_id="app-a", dev_eui=row.node.dev_eui))
    topic = f"application/app-a/device/{row.node.dev_eui}/event/{kind}"
    return handle_message(topic, json_format.MessageToJson(message).encode())


def report(row, result=codec.ReportResult.APPLIED, *, mhz=None, duty=None, dedup="u-1"):
    body = codec.encode_report(
        codec.ConfigReport(
            result,
            codec.Modulation.PWM,
            mhz if mhz is not None else row.frequency_hz * 1000 - 7,
            row.duty_cycle_pct if duty is None else duty,
            0,
        )
    )
    return send(row, "up", integration.UplinkEvent(deduplication_id=dedup, f_port=2, data=body))


def test_txack_marks_the_downlink_sent_once(configuration):
    row = published(configuration)
    assert send(row, "txack", integration.TxAckEvent(queue_item_id=str(row.downlink_id))).status == "handled"
    assert send(row, "txack", integration.TxAckEvent(queue_item_id=str(row.downlink_id))).status == "duplicate"
    row.refresh_from_db()
    assert row.state == State.SENT and row.sent_at is not None
    assert TraceEvent.objects.filter(kind="delivery.sent").count() == 1


def test_a_txack_for_a_row_put_back_to_queued_still_counts_it_sent(configuration):
    row = configuration.node_configurations.select_related("node").get(position=0)
    NodeConfiguration.objects.filter(pk=row.pk).update(attempts=1, reason="broker unreachable; attempt 2…")
    assert send(row, "txack", integration.TxAckEvent(queue_item_id=str(row.downlink_id))).status == "handled"
    row.refresh_from_db()
    assert (row.state, row.reason) == (State.SENT, "")


def test_a_txack_for_someone_elses_downlink_changes_nothing(configuration):
    row = published(configuration)
    outcome = send(row, "txack", integration.TxAckEvent(queue_item_id=str(uuid.uuid4())))
    assert outcome.status == "unknown_downlink"
    row.refresh_from_db()
    assert row.state == State.PUBLISHED


def test_an_applied_report_stores_the_achieved_frequency(configuration):
    row = published(configuration)
    assert report(row).status == "handled"
    row.refresh_from_db()
    assert (row.state, row.achieved_frequency_mhz, row.report_event_id) == (State.APPLIED, 199_993, "u-1")
    event = TraceEvent.objects.get(kind="delivery.applied")
    assert "199.993 Hz" in event.message and event.data["state"] == "applied"


def test_a_duplicate_report_changes_nothing_even_with_another_row_pending(configuration):
    first, second = published(configuration, 0), published(configuration, 1)
    assert report(first, dedup="same").status == "handled"
    assert report(first, dedup="same").status == "duplicate"
    second.refresh_from_db()
    assert second.state == State.PUBLISHED


@pytest.mark.parametrize(
    ("result", "reason"),
    [
        (codec.ReportResult.BAD_LENGTH, "the node refused the payload: bad length"),
        (codec.ReportResult.UNKNOWN_MODULATION, "the node refused the payload: unknown modulation"),
        (codec.ReportResult.OUT_OF_RANGE, "the node refused the payload: a parameter is out of range"),
    ],
)
def test_a_report_of_a_refused_payload_fails_with_the_nodes_reason(configuration, result, reason):
    row = published(configuration)
    report(row, result, mhz=0, duty=0)
    row.refresh_from_db()
    assert (row.state, row.reason) == (State.FAILED, reason)
    assert TraceEvent.objects.get(kind="delivery.failed").level == "error"


def test_a_report_showing_another_light_fails_the_row(configuration):
    row = published(configuration)
    report(row, duty=20)
    row.refresh_from_db()
    assert row.state == State.FAILED
    assert row.reason == "the node shows PWM 199.993 Hz, 20 %, not the requested PWM 200 Hz, 50 %"


def test_reports_are_matched_to_the_pending_row_whose_light_they_show(testbed, users, nodes):
    a = create_configuration(
        testbed=testbed, user=users["operator"], modulation="pwm", nodes=nodes[:1], frequency_hz=500, duty_cycle_pct=10
    )
    b = create_configuration(
        testbed=testbed, user=users["operator"], modulation="pwm", nodes=nodes[:1], frequency_hz=600, duty_cycle_pct=30
    )
    row_a, row_b = published(a), published(b)
    report(row_b, dedup="r-b")  # the second downlink's report arrives first
    row_a.refresh_from_db(), row_b.refresh_from_db()
    assert (row_a.state, row_b.state) == (State.PUBLISHED, State.APPLIED)


def test_of_two_pending_rows_of_one_duty_cycle_a_report_applies_the_one_of_its_frequency(testbed, users, nodes):
    # The first one's report was lost (a broker restart): the second's must not be taken for it.
    operator = users["operator"]
    a, b = (
        create_configuration(
            testbed=testbed, user=operator, modulation="pwm", nodes=nodes[:1], frequency_hz=hz, duty_cycle_pct=40
        )
        for hz in (1349, 1449)
    )
    row_a, row_b = published(a), published(b)
    report(row_b, dedup="r-b")
    row_a.refresh_from_db(), row_b.refresh_from_db()
    assert (row_a.state, row_b.state) == (State.PUBLISHED, State.APPLIED)


@pytest.mark.parametrize(
    ("result", "duty"), [(codec.ReportResult.APPLIED, 20), (codec.ReportResult.OUT_OF_RANGE, None)]
)
def test_a_report_without_an_uplink_id_never_fails_the_next_pending_row(configuration, result, duty):
    row = published(configuration)
    assert report(row, result, duty=duty, dedup="").status == "unmatched"
    row.refresh_from_db()
    assert row.state == State.PUBLISHED
    assert TraceEvent.objects.get(kind="delivery.unmatched_report").level == "warning"


def test_a_report_without_an_uplink_id_still_confirms_the_row_whose_light_it_shows(configuration):
    row = published(configuration)
    assert report(row, dedup="").status == "handled"
    row.refresh_from_db()
    assert row.state == State.APPLIED


def test_a_report_with_nothing_pending_is_a_warning(configuration):
    row = configuration.node_configurations.select_related("node").get(position=0)
    assert report(row).status == "unexpected"
    assert TraceEvent.objects.get(kind="delivery.unexpected_report").level == "warning"


def test_a_downlink_the_node_did_not_acknowledge_fails(configuration):
    row = published(configuration)
    send(row, "ack", integration.AckEvent(queue_item_id=str(row.downlink_id), acknowledged=False))
    row.refresh_from_db()
    assert (row.state, row.reason) == (State.FAILED, "the node did not acknowledge the downlink")


def test_a_negative_ack_that_names_no_downlink_changes_nothing(configuration):
    row = published(configuration)
    assert send(row, "ack", integration.AckEvent(acknowledged=False)).status == "unknown_downlink"
    assert send(row, "ack", integration.AckEvent(acknowledged=True)).status == "unknown_downlink"
    row.refresh_from_db()
    assert row.state == State.PUBLISHED


def test_a_payload_size_log_fails_the_downlink_it_names_readably(configuration):
    row = published(configuration)
    send(
        row,
        "log",
        integration.LogEvent(
            level=integration.LogLevel.ERROR,
            code=integration.LogCode.DOWNLINK_PAYLOAD_SIZE,
            description="Device queue-item discarded because it exceeds the max. payload size",
            context={"max_payload_size": "51", "item_size": "60", "queue_item_id": str(row.downlink_id)},
        ),
    )
    row.refresh_from_db()
    assert row.state == State.FAILED
    assert row.reason == "the network server discarded it: its 60-byte payload exceeds the 51-byte maximum"


def test_a_gateway_refusal_is_a_retry_not_a_failure_and_the_later_txack_and_report_still_count(configuration):
    # ChirpStack keeps the queue item after DOWNLINK_GATEWAY and sends it at its next chance.
    row = published(configuration)
    outcome = send(
        row,
        "log",
        integration.LogEvent(
            level=integration.LogLevel.ERROR,
            code=integration.LogCode.DOWNLINK_GATEWAY,
            description="DUTY_CYCLE_OVERFLOW",
        ),
    )
    assert outcome.status == "handled"
    row.refresh_from_db()
    assert row.state == State.PUBLISHED
    warning = TraceEvent.objects.get(kind="network_server.gateway_retry")
    assert warning.level == "warning" and "duty-cycle budget is used up" in warning.message
    assert send(row, "txack", integration.TxAckEvent(queue_item_id=str(row.downlink_id))).status == "handled"
    assert report(row).status == "handled"
    row.refresh_from_db()
    assert row.state == State.APPLIED


def test_an_expired_downlink_fails_as_expired(configuration):
    row = published(configuration)
    send(
        row,
        "log",
        integration.LogEvent(
            level=integration.LogLevel.ERROR,
            code=integration.LogCode.EXPIRED,
            description="Device queue-item discarded because it has expired",
            context={"queue_item_id": str(row.downlink_id)},
        ),
    )
    row.refresh_from_db()
    assert row.state == State.FAILED and row.reason.startswith("expired")


def test_the_nodes_report_wins_over_a_timeout_that_gave_up_on_its_row(configuration, settings):
    settings.DELIVERY_REPORT_TIMEOUT_S = 60
    row = published(configuration)
    NodeConfiguration.objects.filter(pk=row.pk).update(
        state=State.SENT, sent_at=timezone.now() - dt.timedelta(seconds=61)
    )
    assert delivery.expire_overdue() == 1
    assert report(row, dedup="late-1").status == "handled"
    row.refresh_from_db()
    assert (row.state, row.reason, row.failed_at) == (State.APPLIED, "", None)
    assert row.achieved_frequency_mhz == row.frequency_hz * 1000 - 7
    late = TraceEvent.objects.filter(kind="delivery.applied").get()
    assert "after all" in late.message and late.data["late"] is True
    assert report(row, dedup="late-1").status == "duplicate"


def test_a_late_report_does_not_revive_a_row_the_node_has_since_replaced_or_one_that_was_cancelled(configuration):
    first, second = published(configuration, 0), published(configuration, 1)
    NodeConfiguration.objects.filter(pk=first.pk).update(state=State.FAILED, reason=delivery.NO_REPORT_REASON)
    NodeConfiguration.objects.filter(pk=second.pk).update(state=State.FAILED, reason="cancelled by operator")
    # The second row's node (another node) shows its light: a cancelled row is not revived.
    assert report(second, dedup="u-2").status == "unexpected"
    second.refresh_from_db()
    assert second.state == State.FAILED
    # A newer row of the first node applied since: the old light's late report changes nothing.
    newer = create_configuration(
        testbed=configuration.testbed,
        user=configuration.created_by,
        modulation="pwm",
        nodes=[first.node],
        frequency_hz=900,
        duty_cycle_pct=50,
    )
    applied = published(newer)
    NodeConfiguration.objects.filter(pk=applied.pk).update(state=State.APPLIED)
    assert report(first, dedup="u-3").status == "unexpected"
    first.refresh_from_db()
    assert first.state == State.FAILED


def test_an_informational_log_is_traced_and_changes_no_row(configuration):
    row = published(configuration)
    send(row, "log", integration.LogEvent(code=integration.LogCode.UPLINK_F_CNT_RETRANSMISSION, description="retx"))
    row.refresh_from_db()
    assert row.state == State.PUBLISHED
    assert TraceEvent.objects.get(kind="network_server.log").level == "info"


def test_a_sent_downlink_without_a_report_in_time_fails_with_no_report_from_node(configuration, settings):
    settings.DELIVERY_REPORT_TIMEOUT_S = 60
    row = published(configuration)
    NodeConfiguration.objects.filter(pk=row.pk).update(
        state=State.SENT, sent_at=timezone.now() - dt.timedelta(seconds=61)
    )
    fresh = published(configuration, 1)
    NodeConfiguration.objects.filter(pk=fresh.pk).update(state=State.SENT, sent_at=timezone.now())
    assert delivery.expire_overdue() == 1
    assert delivery.expire_overdue() == 0
    row.refresh_from_db(), fresh.refresh_from_db()
    assert (row.state, row.reason) == (State.FAILED, "no report from node")
    assert fresh.state == State.SENT


def test_a_published_downlink_never_transmitted_fails_after_the_send_timeout(configuration, settings):
    settings.DELIVERY_SEND_TIMEOUT_S = 30
    row = published(configuration)
    NodeConfiguration.objects.filter(pk=row.pk).update(published_at=timezone.now() - dt.timedelta(seconds=31))
    delivery.expire_overdue()
    row.refresh_from_db()
    assert (row.state, row.reason) == (State.FAILED, "no transmission acknowledgement from the network server")


def test_the_sweep_gives_rows_a_dead_worker_left_new_slots_and_tasks(configuration, settings, scheduled):
    settings.DELIVERY_SWEEP_GRACE_S = 10
    lost = configuration.node_configurations.get(position=0)
    NodeConfiguration.objects.filter(pk=lost.pk).update(expected_send_at=timezone.now() - dt.timedelta(minutes=5))
    uplinks.sweep()
    lost.refresh_from_db()
    assert lost.state == State.QUEUED
    assert lost.expected_send_at > configuration.node_configurations.get(position=2).expected_send_at
    assert scheduled == [(lost.pk, lost.expected_send_at)]
    assert TraceEvent.objects.get(kind="delivery.rescheduled").level == "warning"
    uplinks.sweep()
    assert len(scheduled) == 1  # not again while its new slot is ahead


def tts_message(row, kind: str, body: dict):
    from nodes.network_servers.tts import TheThingsStack

    ids = {"device_id": f"eui-{row.node.dev_eui}", "dev_eui": row.node.dev_eui.upper()}
    payload = json.dumps({"end_device_ids": ids, **body}).encode()
    tts = TheThingsStack(api_url="http://127.0.0.1:1", api_key="k")
    return handle_message(f"v3/app-a/devices/eui-{row.node.dev_eui}/{kind}", payload, network_server=tts)


def test_tts_down_queued_publishes_a_row_we_had_taken_for_unpublished_and_leaves_a_published_one(configuration):
    row = configuration.node_configurations.select_related("node").get(position=0)
    queued = {"downlink_queued": {"correlation_ids": [f"vlp:downlink:{row.downlink_id}"]}}
    assert tts_message(row, "down/queued", queued).status == "handled"
    row.refresh_from_db()
    assert row.state == State.PUBLISHED and row.published_at is not None
    assert tts_message(row, "down/queued", queued).status == "handled"
    assert TraceEvent.objects.filter(kind="delivery.published").count() == 1


def test_a_simulated_report_is_traced_and_applies_nothing(configuration):
    row = published(configuration)
    body = codec.encode_report(
        codec.ConfigReport(codec.ReportResult.APPLIED, codec.Modulation.PWM, row.frequency_hz * 1000, 50, 0)
    )
    up = {
        "simulated": True,
        "uplink_message": {"f_port": 2, "f_cnt": 3, "frm_payload": base64.b64encode(body).decode()},
    }
    assert tts_message(row, "up", up).status == "simulated"
    row.refresh_from_db()
    assert row.state == State.PUBLISHED
    assert TraceEvent.objects.get(kind="network_server.simulated_uplink").level == "warning"
