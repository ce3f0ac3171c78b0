"""The listener (``manage.py mqtt_listen``): its methods, driven without a broker loop."""

import datetime as dt
import json
import random
import signal
import struct
import time

import pytest
from chirpstack_api import integration
from django.core.cache import caches
from google.protobuf import json_format

from nodes import uplinks
from nodes.management.commands.mqtt_listen import Command
from nodes.models import Node
from nodes.network_servers.virtual import VirtualNetworkServer
from vlp_site.mqtt import status
from vlp_site.mqtt.connection import Message
from vlp_site.trace.models import TraceEvent


@pytest.fixture(autouse=True)
def shared_cache(settings, tmp_path):
    # Listener state goes to the shared cache; keep it out of the developer's var/.
    settings.CACHES = {
        **settings.CACHES,
        "shared": {"BACKEND": "django.core.cache.backends.locmem.LocMemCache", "LOCATION": str(tmp_path)},
    }
    yield
    caches["shared"].clear()


@pytest.fixture
def listener():
    command = Command()
    command.setup(tick=0.05, client_id="test-listener", network_server=VirtualNetworkServer())
    return command


def up(node, fport, data: bytes, *, dedup="d-1", time=None, app="app-a"):
    message = integration.UplinkEvent(
        deduplication_id=dedup,
        f_port=fport,
        data=data,
        f_cnt=1,
        device_info=integration.DeviceInfo(application_id=app, dev_eui=node.dev_eui),
    )
    if time:
        message.time.FromDatetime(time)
    return f"application/{app}/device/{node.dev_eui}/event/up", json_format.MessageToJson(message).encode()


def alive_payload(battery_mv=3301, temperature_cc=2456):
    return struct.pack(">HhBI", battery_mv, temperature_cc, 1, 600)


def test_an_alive_uplink_updates_the_nodes_health(listener, nodes):
    at = dt.datetime(2030, 1, 1, 12, 0, tzinfo=dt.UTC)
    outcome = listener.handle_payload(*up(nodes[0], 1, alive_payload(), time=at))
    assert outcome.status == "handled"
    node = Node.objects.get(pk=nodes[0].pk)
    assert (node.battery_mv, node.temperature_c) == (3301, 24.56)
    assert node.last_seen_at <= dt.datetime.now(dt.UTC)  # never in the future


def test_a_duplicate_or_older_alive_uplink_changes_nothing(listener, nodes):
    earlier = dt.datetime(2024, 1, 1, 12, 0, tzinfo=dt.UTC)
    listener.handle_payload(*up(nodes[0], 1, alive_payload(3300), time=earlier + dt.timedelta(minutes=1)))
    assert (
        listener.handle_payload(*up(nodes[0], 1, alive_payload(3300), time=earlier + dt.timedelta(minutes=1))).status
        == "duplicate"
    )
    assert listener.handle_payload(*up(nodes[0], 1, alive_payload(2900), time=earlier)).status == "duplicate"
    assert Node.objects.get(pk=nodes[0].pk).battery_mv == 3300


def test_an_alive_uplink_is_traced_for_live_pages_once(listener, nodes):
    at = dt.datetime(2024, 1, 1, 12, 0, tzinfo=dt.UTC)
    listener.handle_payload(*up(nodes[0], 1, alive_payload(3301), time=at))
    listener.handle_payload(*up(nodes[0], 1, alive_payload(3301), time=at))  # a duplicate changes nothing
    events = list(TraceEvent.objects.filter(kind="node.alive"))
    assert len(events) == 1 and events[0].level == "debug"
    assert events[0].data == {
        "dev_eui": nodes[0].dev_eui,
        "battery_mv": 3301,
        "temperature_c": 24.56,
        "last_seen_at": at.isoformat(),
    }


def test_a_join_is_traced_once(listener, nodes):
    message = integration.JoinEvent(deduplication_id="j1", dev_addr="01ab23cd")
    message.time.FromDatetime(dt.datetime(2024, 5, 1, tzinfo=dt.UTC))
    topic = f"application/app-a/device/{nodes[1].dev_eui}/event/join"
    payload = json_format.MessageToJson(message).encode()
    assert listener.handle_payload(topic, payload).status == "handled"
    assert listener.handle_payload(topic, payload).status == "duplicate"
    event = TraceEvent.objects.get(kind="node.joined")
    assert "node-2" in event.message and "01ab23cd" in event.message


@pytest.mark.parametrize(
    ("topic_kind", "payload", "detail"),
    [
        ("up", b"{oops", "not a ChirpStack up event"),
        ("up", b'{"fPort": 2, "data": "%%%"}', "data is not base64"),
        ("txack", b'{"queueItemId": "123"}', "not a UUID"),
    ],
)
def test_a_malformed_message_is_traced_as_a_warning_and_changes_nothing(listener, nodes, topic_kind, payload, detail):
    topic = f"application/app-a/device/{nodes[0].dev_eui}/event/{topic_kind}"
    outcome = listener.handle_payload(topic, payload)
    assert outcome.status == "malformed" and detail in outcome.detail
    event = TraceEvent.objects.get(kind="listener.malformed")
    assert event.level == "warning" and event.testbed == nodes[0].testbed
    assert Node.objects.get(pk=nodes[0].pk).last_seen_at is None


def test_a_payload_of_the_wrong_length_is_malformed(listener, nodes):
    outcome = listener.handle_payload(*up(nodes[0], 1, b"\x01\x02\x03"))
    assert outcome.status == "malformed"
    assert "must be 9 bytes, got 3" in TraceEvent.objects.get(kind="listener.malformed").message


def test_an_event_from_an_unknown_device_is_traced_on_the_applications_testbed(listener, testbed):
    stranger = Node(dev_eui="00000000000000ff")
    assert listener.handle_payload(*up(stranger, 1, alive_payload())).status == "unknown_device"
    event = TraceEvent.objects.get(kind="listener.unknown_device")
    assert event.testbed == testbed and "00000000000000ff" in event.message


def test_an_event_of_a_known_device_from_another_application_is_not_applied(listener, nodes, other_testbed):
    topic, payload = up(nodes[0], 1, alive_payload(), app="app-b")
    assert listener.handle_payload(topic, payload).status == "unknown_device"
    assert TraceEvent.objects.get(kind="listener.unknown_device").testbed == other_testbed
    assert Node.objects.get(pk=nodes[0].pk).battery_mv is None


def test_a_flood_of_malformed_messages_costs_the_trace_a_summary(listener, nodes, monkeypatch):
    budget = uplinks.WarningBudget(per_window=5, window_s=3600)
    monkeypatch.setattr(uplinks, "_budget", budget)
    for _ in range(50):
        listener.handle_payload(f"application/app-a/device/{nodes[0].dev_eui}/event/up", b"garbage")
    assert TraceEvent.objects.filter(kind="listener.malformed").count() == 5
    assert listener.counts["malformed"] == 50


def test_a_thousand_random_messages_leave_the_listener_working_and_the_rows_intact(listener, nodes):
    rng = random.Random(7)
    kinds = ["up", "join", "ack", "txack", "log", "status", "location", "nonsense"]
    for _ in range(1000):
        eui = rng.choice([nodes[0].dev_eui, "ffffffffffffffff", "zz"])
        topic = f"application/{rng.choice(['app-a', 'app-b', 'x'])}/device/{eui}/event/{rng.choice(kinds)}"
        payload = rng.choice(
            [
                rng.randbytes(rng.randint(0, 64)),
                json.dumps({"fPort": rng.randint(-5, 300), "data": rng.choice(["", "AAA=", "###", 5])}).encode(),
                json.dumps({"queueItemId": str(rng.random()), "deviceInfo": {"devEui": 12}}).encode(),
                b"[" * 2000,
            ]
        )
        listener.process([("message", Message(topic, payload, 1, False, 0.0))])
    assert Node.objects.get(pk=nodes[0].pk).battery_mv is None
    assert sum(listener.counts.values()) == 1000
    # …and it still handles a good message.
    assert listener.handle_payload(*up(nodes[0], 1, alive_payload(3000))).status == "handled"


def test_a_batch_is_one_transaction_with_a_savepoint_per_message(listener, nodes):
    good = Message(*up(nodes[0], 1, alive_payload(3111)), 1, False, 0.0)
    bad = Message(f"application/app-a/device/{nodes[1].dev_eui}/event/up", b"{bad", 1, False, 0.0)
    listener.process([("message", bad), ("message", good)])
    assert Node.objects.get(pk=nodes[0].pk).battery_mv == 3111


def test_it_subscribes_to_the_events_of_every_testbeds_application(listener, testbed, other_testbed, settings):
    assert listener.wanted_filters() == {"application/app-a/device/+/event/+", "application/app-b/device/+/event/+"}
    settings.MQTT_LISTENER_SHARE_GROUP = "vlp"
    assert "$share/vlp/application/app-a/device/+/event/+" in listener.wanted_filters()


def test_broker_state_changes_are_traced_and_recorded_for_the_api(listener, testbed, client_for, users):
    listener.broker_state_changed("connected", 1_700_000_000.0, "")
    assert TraceEvent.objects.get(kind="broker.connected").testbed == testbed
    body = client_for(users["staff"]).get("/api/v1/broker/").json()
    assert body["state"] == "connected" and body["listeners"][0]["client_id"] == "test-listener"
    listener.broker_state_changed("disconnected", 1_700_000_100.0, "connection lost")
    assert TraceEvent.objects.get(kind="broker.disconnected").level == "warning"
    body = client_for(users["staff"]).get("/api/v1/broker/").json()
    assert body["state"] == "disconnected"
    assert body["since"].startswith("2023-11-14T22:15:00")
    assert body["url"] == "mqtt://127.0.0.1:11883"


def test_members_see_the_brokers_state_but_not_where_it_runs_and_others_see_nothing(listener, client_for, users):
    listener.broker_state_changed("connected", 1_700_000_000.0, "")
    body = client_for(users["viewer"]).get("/api/v1/broker/").json()
    assert body["state"] == "connected" and body["url"] == ""
    assert not {"client_id", "host", "pid"} & set(body["listeners"][0])
    refused = client_for(users["outsider"]).get("/api/v1/broker/")
    assert refused.status_code == 403 and "host" not in refused.content.decode()


def test_a_listener_that_stops_is_not_traced_as_having_lost_the_broker(listener, testbed):
    listener.broker_state_changed("connected", 1_700_000_000.0, "")
    listener.broker_state_changed("disconnected", 1_700_000_100.0, "stopped")
    event = TraceEvent.objects.get(kind="broker.disconnected")
    assert event.level == "info" and "stopping" in event.message and "reconnecting" not in event.message


def test_the_broker_endpoint_says_when_no_listener_runs(client_for, users):
    assert client_for(users["viewer"]).get("/api/v1/broker/").json()["state"] == "no listener"
    assert client_for(None).get("/api/v1/broker/").status_code in (401, 403)
    status.record("old", state="connected", since=0.0)
    [entry] = status.listeners(now=status.time.time() + status.STALE_AFTER_S + 1)
    assert (entry["state"], entry["running"]) == ("not running", False)


def test_sigterm_lets_the_current_batch_finish_then_stops_the_loop(listener, nodes):
    listener.inbox.put(("message", Message(*up(nodes[0], 1, alive_payload(3222)), 1, False, 0.0)))
    listener.on_signal(signal.SIGTERM, None)
    assert listener.stopping
    listener.step()  # the loop's last round still handles what it has
    assert Node.objects.get(pk=nodes[0].pk).battery_mv == 3222


def test_periodic_jobs_run_on_tick_and_a_failing_one_does_not_stop_the_others(listener, monkeypatch, db):
    ran = []

    def broken():
        raise RuntimeError("boom")

    monkeypatch.setattr(uplinks, "_periodic", [broken, lambda: ran.append(1)])
    listener.tick()
    assert ran == [1]


def test_a_lost_session_runs_the_session_lost_jobs_once_after_the_grace(listener, monkeypatch, settings, db):
    settings.LISTENER_SESSION_LOSS_GRACE_S = 0.2
    ran = []
    monkeypatch.setattr(uplinks, "_session_lost", [ran.append])
    listener.process([("session", (True, time.time()))])
    assert listener.session_lost is None
    resubscribed = time.time()
    listener.process([("session", (False, resubscribed))])
    assert listener.holding  # the timeouts wait too, even without a disconnect seen first
    listener.step()
    assert ran == []  # late events may still come
    time.sleep(0.25)
    listener.step()
    listener.step()
    assert [moment.timestamp() for moment in ran] == [pytest.approx(resubscribed)]
    assert ran[0].tzinfo is not None and listener.session_lost is None and not listener.holding


def test_a_failing_session_lost_job_does_not_stop_the_others(listener, monkeypatch, settings, db):
    settings.LISTENER_SESSION_LOSS_GRACE_S = 0
    ran = []

    def broken(before):
        raise RuntimeError("boom")

    monkeypatch.setattr(uplinks, "_session_lost", [broken, ran.append])
    listener.process([("session", (False, time.time()))])
    listener.step()
    assert len(ran) == 1


def test_periodic_jobs_wait_from_a_disconnect_until_the_session_is_known_or_recovered(
    listener, monkeypatch, settings, db
):
    settings.LISTENER_SESSION_LOSS_GRACE_S = 0.2
    ticks, recovered = [], []
    monkeypatch.setattr(uplinks, "_periodic", [lambda: ticks.append(1)])
    monkeypatch.setattr(uplinks, "_session_lost", [recovered.append])
    listener.step()
    assert len(ticks) == 1
    listener.on_state("disconnected", time.time(), "")  # paho's thread
    listener._next_tick = 0
    listener.step()
    listener.on_state("connected", time.time(), "")
    listener.on_session(True, time.time())  # the broker kept the session
    listener.step()
    assert len(ticks) == 2  # held while disconnected, on again with the session kept
    listener.on_state("disconnected", time.time(), "")
    listener.on_state("connected", time.time(), "")
    listener.on_session(False, time.time())
    listener._next_tick = 0
    listener.step()
    assert len(ticks) == 2 and recovered == []
    time.sleep(0.25)
    listener.step()  # the session-lost jobs first, then the timeouts
    listener._next_tick = 0
    listener.step()
    assert len(recovered) == 1 and len(ticks) == 3
