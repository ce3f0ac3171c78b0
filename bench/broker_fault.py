"""The broker killed in the middle of a paced run: does every downlink reach an outcome? Prints JSON.

Starts the whole platform (``simulator.harness.Platform``: private Mosquitto, PostgreSQL,
Redis, Celery worker, listener, virtual network server, web) with one US915 DR13 testbed,
whose downlinks are paced about 63 ms apart (so 1 000 take about a minute), and a virtual
network server that takes the real air time and answers 0.2 s later. It POSTs
``--configurations`` configurations over ``--downlinks / --configurations`` nodes through
the API, kills the broker (SIGKILL, ``persistence false``: every session and queued message
is lost) when about half the downlinks have gone out, starts it again ``--kill-s`` seconds
later on the same port, waits until every row is terminal, and prints what happened to the
rows: by final state, by failure reason, and how the failed ones lay in time around the fault.

Needs PostgreSQL, Redis and the mosquitto binary (see ``simulator/harness.py``).
Run: ``.venv/bin/python bench/broker_fault.py [--downlinks 1000] [--kill-s 10]``
(a quick run: ``--downlinks 150 --kill-s 4``).
"""

from __future__ import annotations

import argparse
import collections
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import psycopg  # noqa: E402

from simulator.harness import Platform, exit_unless_services, wait_until  # noqa: E402

SLUG = "bench-fault"
TERMINAL = ("applied", "failed")


def platform_env(timeout_s: float) -> dict:
    return {
        # Short timeouts, so a row whose outcome was lost ends in minutes, not in 2-5 min.
        "DELIVERY_SEND_TIMEOUT_S": str(timeout_s),
        "DELIVERY_REPORT_TIMEOUT_S": str(timeout_s),
        "DELIVERY_RETRY_BACKOFF_S": "1",
        "DELIVERY_RETRY_BACKOFF_MAX_S": "4",
        "DELIVERY_MAX_ATTEMPTS": "20",
        "DELIVERY_SWEEP_GRACE_S": "10",
    }


SIMULATOR = [
    "--airtime-scale",
    "1",
    "--report-delay",
    "0.2",
    "--alive-interval",
    "0",
    "--region",
    "US915",
    "--data-rate",
    "13",
]


def counts(database, configuration_ids) -> dict[str, int]:
    rows = database.execute(
        "SELECT state, count(*) FROM configs_nodeconfiguration WHERE configuration_id = ANY(%s) GROUP BY state",
        [configuration_ids],
    ).fetchall()
    return dict(rows)


def run(
    downlinks: int, configurations: int, kill_s: float, timeout_s: float, kill_at: float, broker_log: str = ""
) -> dict:
    nodes = max(1, downlinks // configurations)
    platform = Platform(
        [{"slug": SLUG, "region": "US915", "dr": 13, "nodes": nodes, "eui_prefix": "70b3d57ef0"}],
        env=platform_env(timeout_s),
        simulator=SIMULATOR,
    )
    if broker_log:  # every packet in and out of the broker, with times: where a message stopped
        with platform.mosquitto.config.open("a") as config:
            config.write("log_type all\nlog_timestamp_format %H:%M:%S.%N\n")
    platform.start()
    try:
        database = psycopg.connect(platform.env["DATABASE_URL"], autocommit=True)
        dev_euis = platform.nodes[SLUG]
        posted_at = time.monotonic()
        wall_posted = time.time()
        ids = []
        client = platform.client(timeout=120)
        for index in range(configurations):
            status, body = client.request(
                "POST",
                "/api/v1/configurations/",
                {
                    "testbed": SLUG,
                    "modulation": "pwm",
                    "nodes": dev_euis,
                    "frequency_hz": 1000 + 100 * index,
                    "duty_cycle_pct": 40,
                    "step": {"frequency_hz": 1},
                },
            )
            if status != 201:
                raise RuntimeError(f"POST failed: {status} {body}")
            ids.append(body["id"])
        client.close()
        total = nodes * configurations
        wait_until(
            lambda: total - counts(database, ids).get("queued", 0) >= kill_at * total,
            600,
            interval=0.05,
            what="the first half of the downlinks",
        )
        killed_at = time.time()
        before_kill = counts(database, ids)
        platform.mosquitto.stop()
        time.sleep(kill_s)
        platform.mosquitto.start()
        restarted_at = time.time()
        wait_until(platform.listener_connected, 30, interval=0.05, what="the listener to reconnect")
        listener_back_s = time.time() - restarted_at
        wait_until(
            lambda: sum(counts(database, ids).get(state, 0) for state in TERMINAL) == total,
            600 + 4 * timeout_s,
            interval=0.5,
            what="every row to be terminal",
        )
        done_s = time.monotonic() - posted_at
        rows = database.execute(
            "SELECT state, reason, attempts, extract(epoch from published_at), extract(epoch from sent_at), "
            "extract(epoch from expected_send_at), downlink_id "
            "FROM configs_nodeconfiguration WHERE configuration_id = ANY(%s)",
            [ids],
        ).fetchall()
        by_state = collections.Counter(row[0] for row in rows)
        by_reason = collections.Counter(row[1] for row in rows if row[0] == "failed")
        failed = [row for row in rows if row[0] == "failed"]
        lost_ids = [str(row[6]) for row in failed]

        def relative(value):
            return None if value is None else round(float(value) - killed_at, 3)

        result = {
            "downlinks": total,
            "nodes": nodes,
            "configurations": configurations,
            "broker_killed_s": kill_s,
            "killed_after_s": round(killed_at - wall_posted, 2),
            "states_at_kill": before_kill,
            "listener_reconnected_after_restart_s": round(listener_back_s, 2),
            "by_state": dict(by_state),
            "failed_by_reason": dict(by_reason),
            "retried_rows": sum(1 for row in rows if row[2]),
            # Seconds relative to the kill: where the lost ones were in their journey.
            "failed_rows": [
                {"published": relative(row[3]), "sent": relative(row[4]), "slot": relative(row[5]), "attempts": row[2]}
                for row in failed[:20]
            ],
            "failed_downlink_ids": lost_ids[:20],
            "durations_s": {
                "post_to_all_terminal": round(done_s, 1),
                "timeouts": timeout_s,
            },
        }
        database.close()
        return result
    finally:
        if broker_log:
            Path(broker_log).write_bytes(platform.mosquitto.log.read_bytes())
            for name in ("listener", "worker", "simulator"):
                Path(f"{broker_log}.{name}").write_text(platform.log(name))
        platform.stop()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--downlinks", type=int, default=1000)
    parser.add_argument("--configurations", type=int, default=1, help="Configurations over the same nodes.")
    parser.add_argument("--kill-s", type=float, default=10.0, help="Seconds the broker stays down.")
    parser.add_argument("--kill-at", type=float, default=0.5, help="Fraction of the downlinks out before the kill.")
    parser.add_argument("--timeout-s", type=float, default=20.0, help="DELIVERY_SEND/REPORT_TIMEOUT_S of the run.")
    parser.add_argument("--broker-log", default="", help="Keep the broker's packet log (and the processes' logs) here.")
    args = parser.parse_args()
    missing = exit_unless_services()
    if missing:
        sys.exit("services missing: " + "; ".join(missing))
    result = run(args.downlinks, args.configurations, args.kill_s, args.timeout_s, args.kill_at, args.broker_log)
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
