#!/usr/bin/env python
"""API latency under the ASGI server on PostgreSQL (platform-core targets).

Creates a scratch database, serves the platform with uvicorn (one process, as
`make run` does), and measures from a keep-alive client on loopback:
  - GET /api/v1/nodes/?page_size=200 with 200 nodes        (target p99 ≤ 40 ms)
  - POST /api/v1/configurations/ for 100 nodes with a step (target p99 ≤ 150 ms)
Prints one JSON object. Usage: bench/api_bench.py [--requests N] [--database-url URL]
"""

from __future__ import annotations

import argparse
import http.client
import json
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def run(env, *args):
    subprocess.run([PY, "manage.py", *args], cwd=ROOT, env=env, check=True, stdout=subprocess.DEVNULL)


def seed(env) -> str:
    code = """
import django; django.setup()
from django.contrib.auth import get_user_model
from rest_framework.authtoken.models import Token
from nodes.models import Membership, Node, Testbed
tb, _ = Testbed.objects.get_or_create(slug="bench", defaults={"name": "Bench"})
user, _ = get_user_model().objects.get_or_create(username="bench-operator")
Membership.objects.get_or_create(user=user, testbed=tb, defaults={"role": "manager"})
Node.objects.bulk_create([Node(testbed=tb, name=f"n{i:03}", dev_eui=f"{i:016x}", x=i * 0.1, y=0.0) for i in range(200)])
print(Token.objects.get_or_create(user=user)[0].key)
"""
    out = subprocess.run([PY, "-c", code], cwd=ROOT, env=env, check=True, capture_output=True, text=True)
    return out.stdout.strip().splitlines()[-1]


STALL_PROBE = """
import sys, time
# Sleeps 1 ms at a time and records how late it wakes: time the machine (a shared VM)
# gave no process at all, which no server code can avoid. Uses almost no CPU itself.
end = time.monotonic() + float(sys.argv[1]); worst = 0.0; over = 0
while time.monotonic() < end:
    start = time.perf_counter(); time.sleep(0.001); late = (time.perf_counter() - start) * 1000 - 1
    worst = max(worst, late); over += late > 20
print(f"{worst:.1f} {over}")
"""


def start_stall_probe(seconds: float) -> subprocess.Popen:
    return subprocess.Popen([PY, "-c", STALL_PROBE, str(seconds)], stdout=subprocess.PIPE, text=True)


def percentiles(samples_ms: list[float]) -> dict[str, float]:
    qs = statistics.quantiles(samples_ms, n=100, method="inclusive")
    return {
        "p50_ms": round(qs[49], 2),
        "p99_ms": round(qs[98], 2),
        "max_ms": round(max(samples_ms), 2),
        "n": len(samples_ms),
    }


def timed(conn, method, path, headers, body=None, expect=200) -> float:
    start = time.perf_counter()
    conn.request(method, path, body=body, headers=headers)
    response = conn.getresponse()
    payload = response.read()
    elapsed = (time.perf_counter() - start) * 1000
    if response.status != expect:
        raise SystemExit(f"{method} {path} answered {response.status}: {payload[:300]!r}")
    return elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--requests", type=int, default=300)
    parser.add_argument(
        "--database-url", default=os.environ.get("BENCH_DATABASE_URL", "postgres://postgres@127.0.0.1:5432/vlp_bench")
    )
    args = parser.parse_args()

    data_dir = tempfile.mkdtemp(prefix="vlp-bench-")
    env = {
        **os.environ,
        "DJANGO_SETTINGS_MODULE": "vlp_site.settings",
        "DATABASE_URL": args.database_url,
        "VLP_DATA_DIR": data_dir,
        "LOG_LEVEL": "WARNING",
    }
    # Production-like: Celery and the Channels layer on Redis (database 15, flushed after).
    env.setdefault("REDIS_URL", "redis://127.0.0.1:6379/15")
    name = args.database_url.rsplit("/", 1)[1]
    admin_url = args.database_url.rsplit("/", 1)[0] + "/postgres"
    subprocess.run(["psql", admin_url, "-qc", f"DROP DATABASE IF EXISTS {name}"], check=True, stderr=subprocess.DEVNULL)
    subprocess.run(["psql", admin_url, "-qc", f"CREATE DATABASE {name}"], check=True)
    run(env, "migrate", "--noinput")
    token = seed(env)

    port = free_port()
    server = subprocess.Popen(
        [
            str(Path(PY).parent / "uvicorn"),
            "vlp_site.asgi:application",
            "--port",
            str(port),
            "--lifespan",
            "off",
            "--no-access-log",
            "--log-level",
            "warning",
        ],
        cwd=ROOT,
        env=env,
    )
    try:
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
        for _ in range(100):
            try:
                conn.request("GET", "/api/schema/")
                conn.getresponse().read()
                break
            except OSError:
                conn.close()
                time.sleep(0.1)
        headers = {"Authorization": f"Token {token}", "Content-Type": "application/json"}
        probe = start_stall_probe(5.0)
        nodes_path = "/api/v1/nodes/?page_size=200"
        for _ in range(20):
            timed(conn, "GET", nodes_path, headers)
        listing = [timed(conn, "GET", nodes_path, headers) for _ in range(args.requests)]
        if os.environ.get("BENCH_DEBUG"):
            print("slowest GETs (index, ms):", sorted(enumerate(listing), key=lambda p: -p[1])[:12], file=sys.stderr)

        dev_euis = [f"{i:016x}" for i in range(100)]
        posts = []
        for k in range(args.requests // 3 + 10):
            body = json.dumps(
                {
                    "testbed": "bench",
                    "modulation": "pwm",
                    "nodes": dev_euis,
                    "frequency_hz": 100 + 150 * (k % 400),
                    "duty_cycle_pct": 50,
                    "step": {"frequency_hz": 1},
                }
            )
            elapsed = timed(conn, "POST", "/api/v1/configurations/", headers, body, expect=201)
            if k >= 10:  # warm-up
                posts.append(elapsed)
    finally:
        server.terminate()
        server.wait(10)
        subprocess.run(["psql", admin_url, "-qc", f"DROP DATABASE IF EXISTS {name}"], check=False)
        if env["REDIS_URL"].endswith("/15"):
            subprocess.run(["redis-cli", "-n", "15", "flushdb"], check=False, stdout=subprocess.DEVNULL)

    worst_stall, stalls = probe.communicate()[0].split()
    result = {
        "server": "uvicorn, 1 process, PostgreSQL",
        "machine_stalls_during_first_5_s": {
            "worst_late_wakeup_ms": float(worst_stall),
            "wakeups_over_20_ms_late": int(stalls),
        },
        "get_nodes_200": {**percentiles(listing), "target_p99_ms": 40},
        "post_configuration_100_nodes": {**percentiles(posts), "target_p99_ms": 150},
    }
    result["targets_met"] = (
        result["get_nodes_200"]["p99_ms"] <= 40 and result["post_configuration_100_nodes"]["p99_ms"] <= 150
    )
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
