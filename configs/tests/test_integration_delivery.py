"""Delivery with the real parts: PostgreSQL, Redis, a private Mosquitto, a Celery worker, the listener,
the web process and the virtual network server, each in its own process (``simulator.harness``).

The tests talk to the platform only as its users do: the REST API, the WebSocket trace and
console, and the MQTT broker. Without the services they skip — except in CI, where they fail.
"""

import base64
import datetime as dt
import json
import random
import threading
import time
import uuid

import paho.mqtt.client as mqtt
import pytest
from paho.mqtt.enums import CallbackAPIVersion
from websockets.sync.client import connect

from configs import codec
from configs.tests.conftest import require_integration_services
from simulator.harness import Platform, downlink_json, wait_until

pytestmark = pytest.mark.integration

TERMINAL = {"applied", "failed"}


@pytest.fixture(scope="module")
def platform():
    require_integration_services()
    running = Platform(
        # US915 DR13 (SF7/500 kHz): downlinks 13 ms on air and no duty-cycle rule, so a
        # 50-node configuration is through in about three seconds.
        [{"slug": "it-fast", "region": "US915", "dr": 13, "nodes": 60, "eui_prefix": "70b3d57ed0"}],
        env={
            "DELIVERY_SEND_TIMEOUT_S": "8",
            "DELIVERY_REPORT_TIMEOUT_S": "8",
            "DELIVERY_RETRY_BACKOFF_S": "0.5",
            "DELIVERY_RETRY_BACKOFF_MAX_S": "2",
            "DELIVERY_MAX_ATTEMPTS": "15",
            "DELIVERY_SWEEP_GRACE_S": "10",
            "MQTT_PUBLISH_TIMEOUT_S": "2",
        },
    ).start()
    yield running
    running.stop()


class Subscriber:
    """A plain MQTT client of the test, watching the broker like any other."""

    def __init__(self, port: int, topic_filter: str):
        self.messages: list[tuple[str, bytes, float]] = []
        self.client = mqtt.Client(CallbackAPIVersion.VERSION2, client_id=f"it-{uuid.uuid4().hex[:8]}")
        self.client.on_message = lambda c, u, m: self.messages.append((m.topic, bytes(m.payload), time.monotonic()))
        self.client.connect("127.0.0.1", port)
        self.client.subscribe(topic_filter, qos=1)
        self.client.loop_start()
        time.sleep(0.2)

    def close(self):
        self.client.loop_stop()
        self.client.disconnect()


class TraceSocket:
    """The live trace as a browser receives it, collected in order."""

    def __init__(self, platform: Platform, slug: str):
        self.socket = connect(platform.ws_url(f"/ws/testbeds/{slug}/trace/"), origin=platform.origin)
        self.events: list[dict] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        try:
            for raw in self.socket:
                message = json.loads(raw)
                if message.get("type") == "event":
                    self.events.append(message["event"])
        except Exception:
            pass

    def close(self):
        self.socket.close()


def configure(platform, dev_euis, frequency_hz, **extra):
    status, body = platform.api(
        "POST",
        "/api/v1/configurations/",
        {
            "testbed": "it-fast",
            "modulation": "pwm",
            "nodes": dev_euis,
            "frequency_hz": frequency_hz,
            "duty_cycle_pct": 40,
            "step": {"frequency_hz": 10},
            **extra,
        },
    )
    assert status == 201, body
    return body


def configuration(platform, pk):
    status, body = platform.api("GET", f"/api/v1/configurations/{pk}/")
    assert status == 200
    return body


def wait_terminal(platform, pk, timeout):
    return wait_until(
        lambda: (body := configuration(platform, pk))
        and all(row["state"] in TERMINAL for row in body["node_configurations"])
        and body,
        timeout,
        interval=0.1,
        what=f"configuration {pk} to finish",
    )


def test_a_three_node_configuration_reaches_applied_with_the_exact_downlinks_and_live_events_in_order(platform):
    trace = TraceSocket(platform, "it-fast")
    downlinks = Subscriber(platform.mosquitto.port, "application/it-fast/device/+/command/down")
    try:
        created = configure(platform, platform.nodes["it-fast"][:3], 200)
        rows = created["node_configurations"]
        wait_until(lambda: len(downlinks.messages) >= 3, 10, what="three downlinks on the broker")
        on_broker = {topic: json.loads(payload) for topic, payload, _ in downlinks.messages}
        for message in on_broker.values():  # each expires when the platform would give up on it
            expires = dt.datetime.fromisoformat(message.pop("expiresAt").replace("Z", "+00:00"))
            assert 0 < (expires - dt.datetime.now(dt.UTC)).total_seconds() <= 8  # DELIVERY_SEND_TIMEOUT_S
        assert on_broker == {
            f"application/it-fast/device/{row['dev_eui']}/command/down": downlink_json(row) for row in rows
        }
        done = wait_terminal(platform, created["id"], 15)
        assert [row["state"] for row in done["node_configurations"]] == ["applied"] * 3
        assert [row["achieved_frequency_hz"] for row in done["node_configurations"]] == pytest.approx(
            [200, 210, 220], rel=1e-3
        )
        kinds = ("delivery.published", "delivery.sent", "delivery.applied")
        wait_until(lambda: sum(e["kind"] in kinds for e in trace.events) >= 9, 5, what="the live events")
        order = [(e["kind"], e["data"].get("node_configuration")) for e in trace.events]
        created_at = order.index(("configuration.created", None))
        for row in rows:
            steps = [order.index((kind, row["id"])) for kind in kinds]
            assert created_at < steps[0] < steps[1] < steps[2], order
    finally:
        trace.close()
        downlinks.close()


def test_the_broker_stopping_mid_configuration_loses_no_row_and_the_listener_reconnects(platform):
    nodes = platform.nodes["it-fast"][3:53]
    created = configure(platform, nodes, 5000)
    wait_until(
        lambda: sum(r["state"] != "queued" for r in configuration(platform, created["id"])["node_configurations"]) >= 5,
        10,
        interval=0.02,
        what="the first downlinks",
    )
    platform.mosquitto.stop()
    wait_until(lambda: platform.listener_state() == "disconnected", 5, what="the listener to notice")
    time.sleep(2)
    platform.mosquitto.start()
    back = time.monotonic()
    wait_until(platform.listener_connected, 5, interval=0.05, what="the listener to reconnect within 5 s")
    reconnected_in = time.monotonic() - back
    done = wait_terminal(platform, created["id"], 60)
    states = [row["state"] for row in done["node_configurations"]]
    assert len(states) == 50 and set(states) <= TERMINAL
    assert all(row["reason"] for row in done["node_configurations"] if row["state"] == "failed")
    assert states.count("applied") >= 25, [(r["state"], r["reason"]) for r in done["node_configurations"]]
    assert reconnected_in <= 5
    # Some downlinks had to wait for the broker: they were put back, visibly, and tried again.
    status, trace = platform.api("GET", "/api/v1/trace/?testbed=it-fast&kind=broker.&page_size=50")
    assert {"broker.disconnected", "broker.connected"} <= {event["kind"] for event in trace["results"]}


def test_a_thousand_malformed_messages_leave_the_listener_running_and_nothing_corrupted(platform):
    rng = random.Random(1000)
    victim = platform.nodes["it-fast"][55]
    publisher = mqtt.Client(CallbackAPIVersion.VERSION2)
    publisher.connect("127.0.0.1", platform.mosquitto.port)
    publisher.loop_start()
    kinds = ["up", "join", "ack", "txack", "log", "status", "location"]
    infos = []
    for _ in range(1000):
        eui = rng.choice([victim, "ffffffffffffffff", "not-an-eui"])
        topic = rng.choice(
            [
                f"application/it-fast/device/{eui}/event/{rng.choice(kinds)}",
                f"application/{rng.choice(['it-fast', 'nope'])}/device/{eui}/event/up",
            ]
        )
        payload = rng.choice(
            [
                rng.randbytes(rng.randint(0, 200)),
                json.dumps({"fPort": rng.choice([1, 2, 10, -1]), "data": rng.choice(["AAE=", "*&^", 7, ""])}).encode(),
                json.dumps(
                    {"queueItemId": rng.choice(["x", str(uuid.uuid4())]), "deviceInfo": {"devEui": "x"}}
                ).encode(),
                b'{"fPort": 1, "data": "AQID"}',  # three bytes where alive takes nine
                b"[" * 5000,
            ]
        )
        infos.append(publisher.publish(topic, payload, qos=1))
    # Then one valid alive uplink of another node: the listener handles messages in order,
    # so once that node's battery shows, the flood is behind it (a loaded machine may take
    # longer than the send timeout to get there, and the test's configuration would wait).
    sentinel = platform.nodes["it-fast"][56]
    alive = codec.encode_alive(codec.Alive(3123, 2150, codec.Modulation.PWM, 60))
    body = {"deduplicationId": str(uuid.uuid4()), "fPort": 1, "data": base64.b64encode(alive).decode()}
    infos.append(publisher.publish(f"application/it-fast/device/{sentinel}/event/up", json.dumps(body), qos=1))
    for info in infos:
        info.wait_for_publish(10)
    publisher.loop_stop()
    publisher.disconnect()
    wait_until(
        lambda: platform.api("GET", f"/api/v1/nodes/{sentinel}/")[1]["battery_mv"] == 3123,
        60,
        interval=0.25,
        what="the listener to work through the flood",
    )
    assert platform.alive("listener") and platform.listener_connected()
    created = configure(platform, [victim], 9000)
    done = wait_terminal(platform, created["id"], 20)
    row = done["node_configurations"][0]
    assert row["state"] == "applied", row["reason"]
    status, node = platform.api("GET", f"/api/v1/nodes/{victim}/")
    assert (node["battery_mv"], node["temperature_c"]) == (None, None)
    status, warnings = platform.api("GET", "/api/v1/trace/?testbed=it-fast&kind=listener.&page_size=100")
    assert warnings["count"] >= 10 and {e["level"] for e in warnings["results"]} == {"warning"}


def test_the_mqtt_console_subscribes_and_publishes_through_the_platform_below_its_prefix(platform):
    with connect(platform.ws_url("/ws/testbeds/it-fast/mqtt/"), origin=platform.origin) as console:
        ready = json.loads(console.recv(5))
        assert ready["type"] == "ready" and ready["prefix"] == "application/it-fast/"
        console.send(json.dumps({"type": "subscribe", "filter": "#"}))
        assert "only topics below" in json.loads(console.recv(5))["message"]
        commands = "application/it-fast/device/+/command/down"
        console.send(json.dumps({"type": "subscribe", "filter": commands}))
        assert json.loads(console.recv(5)) == {"type": "subscribed", "filter": commands}
        command = "application/it-fast/device/00000000000000ff/command/down"
        forged = {"type": "publish", "topic": "application/it-fast/device/00000000000000ff/event/up", "payload": "x"}
        console.send(json.dumps(forged))
        assert "command topics" in json.loads(console.recv(5))["message"]
        console.send(json.dumps({"type": "publish", "topic": command, "payload": "x", "retain": True}))
        assert "retained" in json.loads(console.recv(5))["message"]
        console.send(json.dumps({"type": "publish", "topic": command, "payload": "hi", "qos": 1, "retain": False}))
        answers = [json.loads(console.recv(5)) for _ in range(2)]
        by_type = {answer["type"]: answer for answer in answers}
        assert by_type["published"]["qos"] == 1
        assert (by_type["message"]["topic"], by_type["message"]["payload"]) == (command, "hi")
    status, trace = platform.api("GET", "/api/v1/trace/?testbed=it-fast&kind=mqtt_console.")
    assert {e["kind"] for e in trace["results"]} == {"mqtt_console.subscribed", "mqtt_console.published"}
    assert all(e["actor"] == "operator" for e in trace["results"])


def test_a_retired_node_is_gone_from_the_virtual_network_server_too(platform):
    retired, kept = platform.nodes["it-fast"][58], platform.nodes["it-fast"][59]
    status, _ = platform.api("DELETE", f"/api/v1/nodes/{retired}/")
    assert status == 204
    events = Subscriber(platform.mosquitto.port, "application/it-fast/device/+/event/txack")
    publisher = mqtt.Client(CallbackAPIVersion.VERSION2, client_id=f"it-{uuid.uuid4().hex[:8]}")
    publisher.connect("127.0.0.1", platform.mosquitto.port)
    publisher.loop_start()
    try:
        for dev_eui in (retired, kept):  # a downlink straight to the network server, as any client could
            body = {"id": str(uuid.uuid4()), "devEui": dev_eui, "fPort": 10, "data": "AQPoMg=="}
            topic = f"application/it-fast/device/{dev_eui}/command/down"
            publisher.publish(topic, json.dumps(body), qos=1).wait_for_publish(5)
        wait_until(lambda: any(kept in topic for topic, _, _ in events.messages), 5, what="the kept node's txack")
        time.sleep(0.5)
        assert not any(retired in topic for topic, _, _ in events.messages)
    finally:
        publisher.loop_stop()
        publisher.disconnect()
        events.close()
