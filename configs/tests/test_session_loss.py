"""After the broker lost the listener's session: rows whose txack or report may have been dropped
are published again under fresh downlink ids (``delivery.recover_lost_outcomes``)."""

import datetime as dt
import json

from chirpstack_api import integration
from django.utils import timezone

from configs import delivery, uplinks
from configs.choices import State
from configs.models import NodeConfiguration
from configs.services import create_configuration
from configs.tests.test_tasks import RecordingBroker
from configs.tests.test_uplinks import report, send
from nodes import uplinks as node_uplinks
from vlp_site.mqtt import BrokerUnavailable
from vlp_site.trace.models import TraceEvent


def at(configuration, position, state, *, published_s, sent_s=None) -> NodeConfiguration:
    """Put a row in ``state``, published (and sent) that many seconds from now."""
    now = timezone.now()
    row = configuration.node_configurations.select_related("node").get(position=position)
    NodeConfiguration.objects.filter(pk=row.pk).update(
        state=state,
        published_at=None if published_s is None else now + dt.timedelta(seconds=published_s),
        sent_at=None if sent_s is None else now + dt.timedelta(seconds=sent_s),
    )
    row.refresh_from_db()
    return row


def txack(row, downlink_id):
    return send(row, "txack", integration.TxAckEvent(queue_item_id=str(downlink_id)))


def test_rows_on_their_way_before_the_resubscription_are_queued_again_under_fresh_ids(configuration, scheduled):
    lost_txack = at(configuration, 0, State.PUBLISHED, published_s=-5)
    lost_report = at(configuration, 1, State.SENT, published_s=-4, sent_s=-3)
    after = at(configuration, 2, State.PUBLISHED, published_s=1)
    uplinks.recover_lost_session(timezone.now())
    for row in (lost_txack, lost_report):
        old_id = row.downlink_id
        row.refresh_from_db()
        assert row.state == State.QUEUED and row.downlink_id != old_id
        assert (row.published_at, row.sent_at, row.attempts) == (None, None, 1)
        assert row.expected_send_at is not None and "broker's session" in row.reason
    after.refresh_from_db()
    assert after.state == State.PUBLISHED
    assert sorted(scheduled) == sorted((row.pk, row.expected_send_at) for row in (lost_txack, lost_report))
    event = TraceEvent.objects.get(kind="delivery.republished")
    assert event.level == "warning"
    assert {(entry["node_configuration"], entry["was"]) for entry in event.data["node_configurations"]} == {
        (lost_txack.pk, "published"),
        (lost_report.pk, "sent"),
    }
    # Nothing is left at risk: a second loss before anything moved publishes nothing again.
    uplinks.recover_lost_session(timezone.now())
    assert len(scheduled) == 2


def test_the_republished_row_reaches_applied_and_its_old_ids_late_events_change_nothing(
    configuration, scheduled, monkeypatch
):
    row = at(configuration, 0, State.SENT, published_s=-4, sent_s=-3)
    old_id = row.downlink_id
    delivery.recover_lost_outcomes(timezone.now())
    assert txack(row, old_id).status == "unknown_downlink"
    broker = RecordingBroker()
    NodeConfiguration.objects.filter(pk=row.pk).update(expected_send_at=timezone.now())  # its slot has come
    row.refresh_from_db()
    assert delivery.publish(row.pk, connection=broker, network_server=None).outcome == "published"
    [(topic, payload, qos)] = broker.published
    assert json.loads(payload)["id"] == str(row.downlink_id) != str(old_id)
    assert txack(row, row.downlink_id).status == "handled"
    assert report(row).status == "handled"
    row.refresh_from_db()
    assert row.state == State.APPLIED


def test_a_row_without_a_timestamp_before_the_cut_is_not_touched(configuration, scheduled):
    # Sent straight from queued (a txack for a publish the worker took for failed), after the cut.
    row = at(configuration, 0, State.SENT, published_s=None, sent_s=2)
    before_that = at(configuration, 1, State.SENT, published_s=None, sent_s=-2)
    assert [pk for pk, _ in delivery.recover_lost_outcomes(timezone.now())] == [before_that.pk]
    row.refresh_from_db()
    assert row.state == State.SENT


def test_a_row_whose_node_has_a_later_configuration_fails_instead_of_undoing_it(
    testbed, users, nodes, configuration, scheduled
):
    older = at(configuration, 0, State.SENT, published_s=-4, sent_s=-3)
    later = create_configuration(
        testbed=testbed, user=users["operator"], modulation="pwm", nodes=nodes[:1], frequency_hz=900, duty_cycle_pct=50
    )
    again = delivery.recover_lost_outcomes(timezone.now())
    older.refresh_from_db()
    assert older.state == State.FAILED and "a later configuration of the node replaced it" in older.reason
    assert older.pk not in [pk for pk, _ in again]
    assert later.node_configurations.get().state == State.QUEUED


def test_the_listener_job_is_registered():
    assert uplinks.recover_lost_session in node_uplinks.session_lost_jobs()


class UncertainBroker:
    """A publish paho took but the broker never acknowledged: paho re-sends it after reconnecting."""

    def __init__(self, handed_over):
        self.handed_over = handed_over

    def publish(self, topic, payload, *, qos=1, retain=False, timeout=None):
        raise BrokerUnavailable("no acknowledgement in time", handed_over=self.handed_over)


def test_a_retry_after_a_publish_of_unknown_fate_goes_under_a_fresh_id(configuration, scheduled):
    # The old id may still reach the network server, whose txack may be lost and which
    # would take a retry under the same id for a duplicate, never answered.
    row = configuration.node_configurations.select_related("node").get(position=0)
    old_id = row.downlink_id
    assert delivery.publish(row.pk, connection=UncertainBroker(True)).outcome == "retry"
    row.refresh_from_db()
    assert row.state == State.QUEUED and row.downlink_id != old_id
    event = TraceEvent.objects.get(kind="delivery.retry")
    assert (event.data["downlink_id"], event.data["previous_downlink_id"]) == (str(row.downlink_id), str(old_id))
    # paho's copy of the first attempt arrives after all: its txack matches nothing, the retry goes on.
    assert txack(row, old_id).status == "unknown_downlink"


def test_a_retry_after_a_publish_that_never_left_keeps_its_id(configuration, scheduled):
    row = configuration.node_configurations.get(position=0)
    assert delivery.publish(row.pk, connection=UncertainBroker(False)).outcome == "retry"
    assert NodeConfiguration.objects.get(pk=row.pk).downlink_id == row.downlink_id
