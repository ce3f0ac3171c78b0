#!/usr/bin/env python
"""API benchmarks against the real platform on PostgreSQL (platform-core targets); prints JSON.

Runs the whole platform in real processes (``simulator.harness.Platform``: uvicorn
web, Celery worker, listener, virtual network server, a private Mosquitto, Redis,
a scratch PostgreSQL database) and measures from clients on loopback:

1. ``post``: POST /api/v1/configurations/ for one node → its downlink on the broker
   (``delivery_bench.post_to_downlink``)                       target p50 ≤ 25 ms, p99 ≤ 60 ms
2. ``list``: GET /api/v1/nodes/?testbed=…&page_size=1000, 1 000 nodes,
   one keep-alive client                                      target p50 ≤ 100 ms
3. ``concurrent``: 50 keep-alive clients GET /api/v1/nodes/ (paginated, 50 a page)
   as fast as they can for ``--seconds``                       target ≥ 200 requests/s, p99 ≤ 500 ms

Usage: bench/api_bench.py [--parts post,list,concurrent] [--web-workers N] [--seconds S]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from delivery_bench import post_to_downlink  # noqa: E402

from simulator.harness import Platform, exit_unless_services  # noqa: E402

LIST_NODES = 1000
CLIENTS = 50
TARGETS = {
    "post_to_downlink": {"p50_ms": 25, "p99_ms": 60},
    "get_1000_nodes": {"p50_ms": 100},
    "concurrent_get_nodes": {"min_requests_per_s": 200, "p99_ms": 500},
}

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
    return subprocess.Popen([sys.executable, "-c", STALL_PROBE, str(seconds)], stdout=subprocess.PIPE, text=True)


def read_stall_probe(probe: subprocess.Popen) -> dict:
    worst, stalls = probe.communicate()[0].split()
    return {"worst_late_wakeup_ms": float(worst), "wakeups_over_20_ms_late": int(stalls)}


def quantiles(samples_ms: list[float]) -> dict[str, float]:
    qs = statistics.quantiles(samples_ms, n=100, method="inclusive")
    return {"p50_ms": round(qs[49], 2), "p99_ms": round(qs[98], 2), "max_ms": round(max(samples_ms), 2)}


def get_1000_nodes(platform: Platform, requests: int = 100) -> dict:
    path = f"/api/v1/nodes/?testbed=bench-list&page_size={LIST_NODES}"
    client = platform.client()
    samples = []
    for i in range(requests + 10):
        started = time.perf_counter()
        status, body = client.request("GET", path)
        elapsed = (time.perf_counter() - started) * 1000
        assert status == 200 and len(body["results"]) == LIST_NODES, (status, str(body)[:200])
        if i >= 10:  # warm-up
            samples.append(elapsed)
    client.close()
    return {"samples": len(samples), "nodes": LIST_NODES, **quantiles(samples)}


async def _http_client(port: int, request: bytes, until: float, measure_from: float, latencies: list, errors: list):
    """One keep-alive HTTP/1.1 client: requests back to back until ``until``."""
    reader, writer = await asyncio.open_connection("127.0.0.1", port)
    try:
        while time.perf_counter() < until:
            started = time.perf_counter()
            writer.write(request)
            head = await reader.readuntil(b"\r\n\r\n")
            status = int(head.split(b" ", 2)[1])
            length, chunked = 0, False
            for line in head.split(b"\r\n")[1:]:
                name, _, value = line.partition(b":")
                name = name.strip().lower()
                if name == b"content-length":
                    length = int(value)
                elif name == b"transfer-encoding" and b"chunked" in value.lower():
                    chunked = True
            if chunked:
                while True:
                    size = int((await reader.readline()).split(b";")[0], 16)
                    await reader.readexactly(size + 2)
                    if size == 0:
                        break
            else:
                await reader.readexactly(length)
            if started >= measure_from:
                (latencies if status == 200 else errors).append((time.perf_counter() - started) * 1000)
    finally:
        writer.close()


def _web_cpu_s(platform: Platform) -> float:
    """CPU seconds used so far by the web process and its uvicorn workers (Linux /proc)."""
    parent = platform.processes["web"].pid
    pids = [parent]
    try:
        for task in Path(f"/proc/{parent}/task").iterdir():
            pids += [int(pid) for pid in (task / "children").read_text().split()]
    except OSError:
        return float("nan")
    total = 0
    for pid in set(pids):
        try:
            fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        total += int(fields[11]) + int(fields[12])  # utime, stime
    return total / os.sysconf("SC_CLK_TCK")


def concurrent_get_nodes(platform: Platform, seconds: float, clients: int = CLIENTS, warm_up: float = 3.0) -> dict:
    request = (
        f"GET /api/v1/nodes/ HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: Token {platform.token}\r\n\r\n"
    ).encode()
    latencies: list[float] = []
    errors: list[float] = []

    cpu = {}

    async def run():
        start = time.perf_counter()
        measure_from, until = start + warm_up, start + warm_up + seconds

        async def sample_cpu():
            await asyncio.sleep(warm_up)
            cpu["from"] = _web_cpu_s(platform)
            await asyncio.sleep(seconds)
            cpu["to"] = _web_cpu_s(platform)

        await asyncio.gather(
            sample_cpu(),
            *(_http_client(platform.web_port, request, until, measure_from, latencies, errors) for _ in range(clients)),
        )

    try:
        import uvloop

        uvloop.run(run())
    except ImportError:
        asyncio.run(run())
    return {
        "clients": clients,
        "seconds": seconds,
        "requests": len(latencies),
        "errors": len(errors),
        "requests_per_s": round(len(latencies) / seconds, 1),
        **quantiles(latencies),
        # What each request cost the web processes (all threads), whatever else the machine ran.
        "web_cpu_ms_per_request": round((cpu["to"] - cpu["from"]) * 1000 / max(1, len(latencies)), 2),
    }


PARTS = {"post": "post_to_downlink", "list": "get_1000_nodes", "concurrent": "concurrent_get_nodes"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n", 1)[0])
    parser.add_argument("--parts", default=",".join(PARTS), help=f"comma-separated, of {', '.join(PARTS)}")
    parser.add_argument(
        "--web-workers",
        type=int,
        default=int(os.environ.get("WEB_CONCURRENCY", "2")),
        help="uvicorn worker processes (default: $WEB_CONCURRENCY, else 2, as the Procfile)",
    )
    parser.add_argument("--seconds", type=float, default=15.0, help="duration of the concurrent part")
    args = parser.parse_args()
    parts = args.parts.split(",")
    unknown = set(parts) - set(PARTS)
    if unknown:
        parser.error(f"unknown parts: {', '.join(sorted(unknown))}")
    exit_unless_services()
    platform = Platform(
        [
            {"slug": "bench-fast", "region": "US915", "dr": 13, "nodes": 200, "eui_prefix": "70b3d57e10"},
            {"slug": "bench-list", "region": "EU868", "dr": 0, "nodes": LIST_NODES, "eui_prefix": "70b3d57e40"},
        ],
        web=["--workers", str(args.web_workers)],
    ).start()
    probe = start_stall_probe(5)
    try:
        results = {}
        for part in parts:
            if part == "post":
                results[PARTS[part]] = post_to_downlink(platform)
            elif part == "list":
                results[PARTS[part]] = get_1000_nodes(platform)
            else:
                concurrent_probe = start_stall_probe(args.seconds + 3)
                results[PARTS[part]] = concurrent_get_nodes(platform, args.seconds)
                results[PARTS[part]]["machine_stalls"] = read_stall_probe(concurrent_probe)
            results[PARTS[part]]["target"] = TARGETS[PARTS[part]]
    finally:
        platform.stop()
    met = {}
    for name, result in results.items():
        target = TARGETS[name]
        met[name] = all(
            result["requests_per_s"] >= bound if key == "min_requests_per_s" else result[key] <= bound
            for key, bound in target.items()
        )
    out = {
        "server": f"uvicorn, {args.web_workers} worker process(es), PostgreSQL, Redis, Celery, Mosquitto",
        "cpus": os.cpu_count(),
        "load_average_1m_at_end": round(os.getloadavg()[0], 2),
        "machine_stalls_during_first_5_s": read_stall_probe(probe),
        **results,
        "targets_met": met,
    }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
