"""The delivery task: one conditional claim, one publish at the row's slot, retries, cancel."""

import base64
import datetime as dt
import json

import pytest
from django.utils import timezone

from configs import delivery, tasks
from configs.choices import State
from configs.models import NodeConfiguration
from configs.services import create_configuration
from vlp_site.mqtt import BrokerUnavailable
from vlp_site.trace.models import TraceEvent


class RecordingBroker:
    """Stands in for the worker's broker connection: records what it is given, or refuses it."""

    def __init__(self, refuse: str | None = None):
        self.refuse = refuse
        self.published = []

    def publish(self, topic, payload, *, qos=1, retain=False, timeout=None):
        if self.refuse:
            raise BrokerUnavailable(self.refuse)
        self.published.append((topic, payload, qos))


@pytest.fixture
def broker(monkeypatch):
    recording = RecordingBroker()
    monkeypatch.setattr(delivery, "get_connection", lambda: recording)
    return recording


def row(configuration, position=0) -> NodeConfiguration:
    return configuration.node_configurations.get(position=position)


def test_the_task_publishes_the_exact_downlink_json_for_the_testbeds_application(configuration, broker, settings):
    first = row(configuration)
    assert tasks.deliver(first.pk) == "published"
    [(topic, payload, qos)] = broker.published
    assert topic == f"application/app-a/device/{first.node.dev_eui}/command/down"
    message = json.loads(payload)
    expires_at = dt.datetime.fromisoformat(message.pop("expiresAt").replace("Z", "+00:00"))
    assert message == {
        "id": str(first.downlink_id),
        "devEui": first.node.dev_eui,
        "confirmed": False,
        "fPort": 10,
        "data": base64.b64encode(bytes.fromhex("01000000c832")).decode(),
    }
    assert qos == 1
    first.refresh_from_db()
    # The network server drops it when the platform would call it failed.
    assert abs((expires_at - first.published_at).total_seconds() - settings.DELIVERY_SEND_TIMEOUT_S) < 1
    assert first.state == State.PUBLISHED and first.published_at is not None
    event = TraceEvent.objects.get(kind="delivery.published")
    assert event.data["node_configuration"] == first.pk and event.data["state"] == "published"


def test_a_second_run_for_a_published_row_does_nothing(configuration, broker):
    first = row(configuration)
    assert tasks.deliver(first.pk) == "published"
    assert tasks.deliver(first.pk) == "skipped"
    assert len(broker.published) == 1
    assert TraceEvent.objects.filter(kind="delivery.published").count() == 1


def test_a_run_that_loses_the_claim_publishes_nothing_and_records_nothing(configuration, broker, monkeypatch):
    # Another worker claims the row between this run's load and its claim.
    first = row(configuration)
    load = delivery._load

    def load_then_lose(pk):
        loaded = load(pk)
        NodeConfiguration.objects.filter(pk=pk).update(state=State.PUBLISHED)
        return loaded

    monkeypatch.setattr(delivery, "_load", load_then_lose)
    assert delivery.publish(first.pk).detail == "claimed elsewhere"
    assert broker.published == [] and not TraceEvent.objects.filter(kind="delivery.published").exists()


def test_a_row_rescheduled_since_it_was_loaded_is_not_claimed_at_its_old_slot(configuration):
    first = delivery._load(row(configuration).pk)
    NodeConfiguration.objects.filter(pk=first.pk).update(
        expected_send_at=first.expected_send_at + dt.timedelta(seconds=5)
    )
    assert not delivery._claim(first, timezone.now())
    assert NodeConfiguration.objects.get(pk=first.pk).state == State.QUEUED


def test_a_row_without_a_slot_is_claimed_too(configuration, broker):
    first = row(configuration)
    NodeConfiguration.objects.filter(pk=first.pk).update(expected_send_at=None)
    assert tasks.deliver(first.pk) == "published"
    first.refresh_from_db()
    assert first.state == State.PUBLISHED and TraceEvent.objects.filter(kind="delivery.published").count() == 1


def test_a_task_that_runs_before_its_slot_reschedules_itself_for_it(configuration, broker, scheduled):
    third = row(configuration, 2)
    assert third.expected_send_at > timezone.now() + dt.timedelta(seconds=20)
    assert tasks.deliver(third.pk) == "not_due"
    assert broker.published == []
    assert scheduled == [(third.pk, third.expected_send_at)]
    third.refresh_from_db()
    assert third.state == State.QUEUED


def test_an_unreachable_broker_puts_the_row_back_with_its_next_attempt_reserved(configuration, scheduled, monkeypatch):
    monkeypatch.setattr(delivery, "get_connection", lambda: RecordingBroker(refuse="not connected"))
    first = row(configuration)
    last_slot = row(configuration, 2).expected_send_at
    assert tasks.deliver(first.pk) == "retry"
    first.refresh_from_db()
    assert first.state == State.QUEUED
    assert first.attempts == 1
    assert first.reason.startswith("broker unreachable; attempt 2 of 8 at ")
    # The retry takes the next free slot of the gateway, after the rows already planned.
    assert first.expected_send_at > last_slot
    assert first.next_attempt_at == first.expected_send_at
    assert scheduled == [(first.pk, first.expected_send_at)]
    warning = TraceEvent.objects.get(kind="delivery.retry")
    assert warning.level == "warning" and "not connected" in warning.message
    assert warning.data["state"] == "queued"


def test_after_the_last_attempt_the_row_fails_with_broker_unreachable(configuration, settings, monkeypatch, scheduled):
    settings.DELIVERY_MAX_ATTEMPTS = 3
    monkeypatch.setattr(delivery, "get_connection", lambda: RecordingBroker(refuse="no PUBACK"))
    first = row(configuration)
    NodeConfiguration.objects.filter(pk=first.pk).update(attempts=2)
    assert tasks.deliver(first.pk) == "failed"
    first.refresh_from_db()
    assert (first.state, first.reason, first.attempts) == (State.FAILED, "broker unreachable", 3)
    assert first.failed_at is not None and first.published_at is None
    assert scheduled == []
    assert TraceEvent.objects.get(kind="delivery.failed").level == "error"


def test_backoff_doubles_up_to_its_cap(settings):
    settings.DELIVERY_RETRY_BACKOFF_S, settings.DELIVERY_RETRY_BACKOFF_MAX_S = 1.0, 5.0
    assert [delivery.backoff(n).total_seconds() for n in (1, 2, 3, 4, 5)] == [1, 2, 4, 5, 5]


def test_a_payload_longer_than_the_data_rate_allows_fails_before_it_is_sent(configuration, broker):
    first = row(configuration)
    NodeConfiguration.objects.filter(pk=first.pk).update(payload=bytes(60))
    assert tasks.deliver(first.pk) == "failed"
    first.refresh_from_db()
    assert first.state == State.FAILED
    assert first.reason == "a 60-byte payload exceeds the 51-byte maximum of EU868 DR0 (SF12/125 kHz)"
    assert broker.published == []


def test_a_testbed_without_an_application_cannot_be_sent_to_by_chirpstack(configuration, broker, settings):
    settings.NETWORK_SERVER = "chirpstack"
    settings.CHIRPSTACK_API_URL, settings.CHIRPSTACK_API_TOKEN = "127.0.0.1:1", "t"
    configuration.testbed.application_id = ""
    configuration.testbed.save()
    first = row(configuration)
    assert tasks.deliver(first.pk) == "failed"
    first.refresh_from_db()
    assert "has no network-server application id" in first.reason


def test_a_task_for_a_deleted_row_does_nothing(configuration, broker):
    pk = row(configuration).pk
    configuration.delete()
    assert tasks.deliver(pk) == "skipped"


def test_creating_a_configuration_enqueues_one_task_per_node_at_its_slot_after_commit(
    testbed, users, nodes, scheduled, django_capture_on_commit_callbacks
):
    with django_capture_on_commit_callbacks(execute=True) as callbacks:
        configuration = create_configuration(
            testbed=testbed,
            user=users["operator"],
            modulation="sin",
            nodes=nodes,
            frequency_hz=50,
            amplitude_pct=80,
            step={"phase_deg": 90},
        )
        assert scheduled == []  # nothing before the commit
    assert len(callbacks) >= 1
    expected = [(r.pk, r.expected_send_at) for r in configuration.node_configurations.order_by("position")]
    assert scheduled == expected


def test_the_delivery_tasks_leave_before_the_trace_events_are_pushed(
    testbed, users, nodes, monkeypatch, django_capture_on_commit_callbacks
):
    # The downlinks must not wait for the browsers: commit hooks run in order.
    happened = []
    monkeypatch.setattr(tasks, "_send", lambda task, pk, at, producer=None: happened.append("task"))
    monkeypatch.setattr(
        "vlp_site.trace.services._push", lambda testbed_id, payloads: happened.extend(p["kind"] for p in payloads)
    )
    with django_capture_on_commit_callbacks(execute=True):
        create_configuration(
            testbed=testbed,
            user=users["operator"],
            modulation="pwm",
            nodes=nodes,
            frequency_hz=500,
            duty_cycle_pct=50,
            step={"frequency_hz": 10},
        )
    assert happened == ["task", "task", "task", "configuration.created", "configuration.scheduled"]


def test_a_large_configuration_hands_its_rows_to_one_fan_out_task(monkeypatch, scheduled):
    at = timezone.now() + dt.timedelta(seconds=30)
    rows = [(pk, at + dt.timedelta(seconds=pk)) for pk in range(1, tasks.FAN_OUT_ABOVE + 2)]
    handed = []
    monkeypatch.setattr(tasks.fan_out, "apply_async", lambda args: handed.append(args))
    assert tasks.enqueue(rows) == len(rows)
    assert scheduled == [] and len(handed) == 1  # one message from the request, not one per row
    # The worker then enqueues one delivery task per row at its slot (the list went as JSON).
    (payload,) = json.loads(json.dumps(handed[0]))
    assert tasks.fan_out(payload) == len(rows)
    assert scheduled == rows


def test_a_small_configuration_enqueues_its_tasks_directly(monkeypatch, scheduled):
    monkeypatch.setattr(tasks.fan_out, "apply_async", lambda args: pytest.fail("no fan-out for a few rows"))
    rows = [(pk, None) for pk in range(1, tasks.FAN_OUT_ABOVE + 1)]
    assert tasks.enqueue(rows) == len(rows) and scheduled == rows


def test_a_broker_refusing_the_fan_out_leaves_the_rows_to_the_sweep(monkeypatch, caplog):
    def refuse(args):
        raise ConnectionError("redis gone")

    monkeypatch.setattr(tasks.fan_out, "apply_async", refuse)
    assert tasks.enqueue([(pk, None) for pk in range(20)]) == 0
    assert "sweep will enqueue" in caplog.text


def test_a_configuration_that_fails_planning_enqueues_nothing(
    testbed, users, nodes, scheduled, django_capture_on_commit_callbacks
):
    with django_capture_on_commit_callbacks(execute=True), pytest.raises(Exception, match="frequency_hz"):
        create_configuration(
            testbed=testbed, user=users["operator"], modulation="pwm", nodes=nodes, frequency_hz=0, duty_cycle_pct=5
        )
    assert scheduled == []


def test_cancel_fails_the_queued_rows_and_leaves_the_published_ones(configuration, broker, users):
    tasks.deliver(row(configuration).pk)
    result = delivery.cancel(configuration, user=users["operator"])
    assert (result.cancelled, result.on_their_way) == (2, 1)
    states = dict(configuration.node_configurations.values_list("position", "state"))
    assert states == {0: State.PUBLISHED, 1: State.FAILED, 2: State.FAILED}
    assert set(configuration.node_configurations.filter(state=State.FAILED).values_list("reason", flat=True)) == {
        "cancelled by operator"
    }
    event = TraceEvent.objects.get(kind="configuration.cancelled")
    assert event.actor == users["operator"] and "1 already on their way" in event.message


def test_a_cancelled_rows_task_does_nothing(configuration, broker, users):
    delivery.cancel(configuration, user=users["operator"])
    assert tasks.deliver(row(configuration, 1).pk) == "skipped"
    assert broker.published == []


def test_the_api_shows_the_schedule_and_the_expected_completion(configuration, client_for, users):
    response = client_for(users["viewer"]).get(f"/api/v1/configurations/{configuration.pk}/")
    assert response.status_code == 200
    body = response.json()
    rows = body["node_configurations"]
    assert [r["expected_send_at"] is not None for r in rows] == [True] * 3
    assert rows[0]["airtime_ms"] == pytest.approx(1318.912)
    assert rows[0]["next_attempt_at"] is None and rows[0]["attempts"] == 0
    last = row(configuration, 2)
    expected_end = last.expected_send_at + dt.timedelta(milliseconds=last.airtime_ms)
    assert dt.datetime.fromisoformat(body["expected_completion_at"]) == expected_end
    assert body["progress"] == {"queued": 3, "published": 0, "sent": 0, "applied": 0, "failed": 0}


def test_operators_cancel_through_the_api_and_viewers_may_not(configuration, client_for, users):
    url = f"/api/v1/configurations/{configuration.pk}/cancel/"
    assert client_for(users["viewer"]).post(url).status_code == 403
    assert client_for(users["outsider"]).post(url).status_code == 404
    response = client_for(users["operator"]).post(url)
    assert response.status_code == 200, response.content
    assert response.json()["cancelled"] == 3
    assert response.json()["configuration"]["progress"]["failed"] == 3
    assert response.json()["configuration"]["expected_completion_at"] is None
