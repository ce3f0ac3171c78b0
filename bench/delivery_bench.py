"""Delivery benchmarks, against the real parts (``simulator.harness``); prints JSON.

1. API POST → downlink on the broker: single-node configurations POSTed to the real
   web process; the time until the ChirpStack downlink with the configuration's id
   arrives at a subscriber of the broker (real Celery worker, Redis, Mosquitto,
   PostgreSQL). The testbed is US915 DR13, whose gateway is free again after 63 ms,
   and POSTs are 100 ms apart, so pacing never delays one: this is the platform's own
   latency. The client keeps its connection open, as the portal does; the POST's
   own response time is printed beside it (the downlink may leave before the
   response is written).
2. A 1 000-node multi-node configuration: the POST's wall time (validated, saved,
   scheduled — 1 000 slots — and 1 000 tasks enqueued), and the planning service alone.
3. Listener: 5 000 alive uplinks published to the broker as fast as possible; the
   rate at which the listener applies them to PostgreSQL (until the last is visible).

Needs PostgreSQL, Redis and the mosquitto binary (see ``simulator/harness.py``).
Run: ``.venv/bin/python bench/delivery_bench.py [--parts post,big,listener]`` (or ``make bench``).
"""

from __future__ import annotations

import argparse
import json
import statistics
import struct
import sys
import threading
import time
import uuid
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import paho.mqtt.client as mqtt  # noqa: E402
import psycopg  # noqa: E402
from chirpstack_api import integration  # noqa: E402
from google.protobuf import json_format  # noqa: E402
from paho.mqtt.enums import CallbackAPIVersion  # noqa: E402

from simulator.harness import Platform, exit_unless_services, wait_until  # noqa: E402

LATENCY_SAMPLES = 300
WARM_UP = 20
BIG = 1000
UPLINKS = 5000


def percentile(values, fraction):
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(fraction * (len(ordered) - 1)))]


def progress(label, done, total):
    width = 30
    filled = int(width * done / total)
    print(f"\r{label:<22} [{'#' * filled}{'.' * (width - filled)}] {done}/{total}", end="", file=sys.stderr, flush=True)
    if done == total:
        print(file=sys.stderr)


def post_to_downlink(platform: Platform) -> dict:
    arrivals: dict[str, float] = {}
    arrived = threading.Condition()

    def on_message(client, userdata, message):
        now = time.perf_counter()
        with arrived:
            arrivals[json.loads(message.payload)["id"]] = now
            arrived.notify_all()

    subscriber = mqtt.Client(CallbackAPIVersion.VERSION2, client_id=f"bench-{uuid.uuid4().hex[:6]}")
    subscriber.on_message = on_message
    subscriber.connect("127.0.0.1", platform.mosquitto.port)
    subscriber.subscribe("application/bench-fast/device/+/command/down", qos=1)
    subscriber.loop_start()
    time.sleep(0.3)
    nodes = platform.nodes["bench-fast"]
    client = platform.client()
    latencies, responses = [], []
    total = LATENCY_SAMPLES + WARM_UP
    for i in range(total):
        started = time.perf_counter()
        status, body = client.request(
            "POST",
            "/api/v1/configurations/",
            {
                "testbed": "bench-fast",
                "modulation": "pwm",
                "nodes": [nodes[i % len(nodes)]],
                "frequency_hz": 1000 + i,
                "duty_cycle_pct": 50,
            },
        )
        answered = time.perf_counter()
        assert status == 201, body
        downlink_id = body["node_configurations"][0]["downlink_id"]
        with arrived:
            arrived.wait_for(lambda d=downlink_id: d in arrivals, timeout=10)
        if i >= WARM_UP:
            latencies.append((arrivals[downlink_id] - started) * 1000)
            responses.append((answered - started) * 1000)
        progress("POST → downlink", i + 1, total)
        time.sleep(max(0.0, 0.1 - (time.perf_counter() - started)))
    client.close()
    subscriber.loop_stop()
    subscriber.disconnect()
    return {
        "samples": len(latencies),
        "response_p50_ms": round(statistics.median(responses), 2),
        "p50_ms": round(statistics.median(latencies), 2),
        "p90_ms": round(percentile(latencies, 0.90), 2),
        "p99_ms": round(percentile(latencies, 0.99), 2),
        "max_ms": round(max(latencies), 2),
        "target": "p50 <= 25 ms, p99 <= 60 ms",
    }


def big_configuration(platform: Platform) -> dict:
    nodes = platform.nodes["bench-big"]
    started = time.perf_counter()
    status, body = platform.api(
        "POST",
        "/api/v1/configurations/",
        {
            "testbed": "bench-big",
            "modulation": "pwm",
            "nodes": nodes,
            "frequency_hz": 100,
            "duty_cycle_pct": 50,
            "step": {"frequency_hz": 7},
        },
        timeout=60,
    )
    api_s = time.perf_counter() - started
    assert status == 201, body
    rows = body["node_configurations"]
    assert len(rows) == BIG and all(row["expected_send_at"] for row in rows)
    service = platform._run([sys.executable, "manage.py", "shell", "-c", SERVICE_TIMING])
    platform.api("POST", f"/api/v1/configurations/{body['id']}/cancel/")
    return {
        "nodes": BIG,
        "api_post_s": round(api_s, 3),
        "service_s": json.loads(service.split("TIMING", 1)[1])["seconds"],
        "expected_completion_at": body["expected_completion_at"],
        "target": "<= 2 s",
    }


SERVICE_TIMING = r"""
import json, time
from django.db import transaction
from configs.services import create_configuration
from nodes.models import Node, Testbed
testbed = Testbed.objects.get(slug="bench-big")
nodes = list(Node.objects.filter(testbed=testbed).order_by("name"))
user = testbed.memberships.first().user
started = time.perf_counter()
with transaction.atomic():
    create_configuration(testbed=testbed, user=user, modulation="sin", nodes=nodes, frequency_hz=20,
                         amplitude_pct=50, step={"frequency_hz": 3}, allow_duplicates=True)
    seconds = time.perf_counter() - started
    transaction.set_rollback(True)
print("TIMING" + json.dumps({"seconds": round(seconds, 3)}))
"""


def listener_throughput(platform: Platform) -> dict:
    nodes = platform.nodes["bench-listen"]
    messages = []
    base = time.time() - 3600
    for i in range(UPLINKS):
        dev_eui = nodes[i % len(nodes)]
        event = integration.UplinkEvent(
            deduplication_id=str(uuid.uuid4()),
            f_port=1,
            f_cnt=i,
            data=struct.pack(">HhBI", 3000 + i // len(nodes), 2000, 1, i),
            device_info=integration.DeviceInfo(application_id="bench-listen", dev_eui=dev_eui),
        )
        event.time.FromSeconds(int(base + i))
        messages.append((f"application/bench-listen/device/{dev_eui}/event/up", json_format.MessageToJson(event)))
    final_battery = 3000 + (UPLINKS - 1) // len(nodes)
    publisher = mqtt.Client(CallbackAPIVersion.VERSION2)
    publisher.max_inflight_messages_set(1000)
    publisher.connect("127.0.0.1", platform.mosquitto.port)
    publisher.loop_start()
    database = psycopg.connect(platform.env["DATABASE_URL"], autocommit=True)

    def applied() -> int:
        return database.execute(
            "SELECT count(*) FROM nodes_node n JOIN nodes_testbed t ON t.id = n.testbed_id "
            "WHERE t.slug = 'bench-listen' AND n.battery_mv = %s",
            (final_battery,),
        ).fetchone()[0]

    started = time.perf_counter()
    infos = [publisher.publish(topic, payload, qos=1) for topic, payload in messages]
    for info in infos:
        info.wait_for_publish(30)
    published_s = time.perf_counter() - started
    wait_until(lambda: applied() == len(nodes), 60, interval=0.02, what="the listener to apply every uplink")
    elapsed = time.perf_counter() - started
    publisher.loop_stop()
    publisher.disconnect()
    database.close()
    return {
        "uplinks": UPLINKS,
        "published_in_s": round(published_s, 3),
        "applied_in_s": round(elapsed, 3),
        "events_per_s": round(UPLINKS / elapsed),
        "target": ">= 500 events/s",
    }


PARTS = {"post": "post_to_downlink", "big": "configuration_1000_nodes", "listener": "listener"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n", 1)[0])
    parser.add_argument("--parts", default=",".join(PARTS), help=f"comma-separated, of {', '.join(PARTS)}")
    parts = parser.parse_args().parts.split(",")
    unknown = set(parts) - set(PARTS)
    if unknown:
        parser.error(f"unknown parts: {', '.join(sorted(unknown))}")
    exit_unless_services()
    platform = Platform(
        [
            {"slug": "bench-fast", "region": "US915", "dr": 13, "nodes": 200, "eui_prefix": "70b3d57e10"},
            {"slug": "bench-big", "region": "EU868", "dr": 0, "nodes": BIG, "eui_prefix": "70b3d57e20"},
            {"slug": "bench-listen", "region": "EU868", "dr": 0, "nodes": 1000, "eui_prefix": "70b3d57e30"},
        ],
    ).start()
    try:
        runs = {"post": post_to_downlink, "big": big_configuration, "listener": listener_throughput}
        results = {PARTS[part]: runs[part](platform) for part in parts}
    finally:
        platform.stop()
    print(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
