"""A broker killed mid-run (SIGKILL, no persistence: every session lost) loses no outcome.

The virtual network server reconnects before the listener and at once re-sends what it had
in flight or queued while the broker was away; the broker accepts it for no one. Before the
listener recovered from its lost session, those rows ended "no report from node" or "no
transmission acknowledgement" (``bench/broker_fault.py`` measures the same at 1 000 downlinks).
"""

import collections
import time

import pytest

from configs.tests.conftest import require_integration_services
from simulator.harness import Platform, wait_until

pytestmark = pytest.mark.integration

NODES = 150


@pytest.fixture(scope="module")
def platform():
    require_integration_services()
    running = Platform(
        # US915 DR13: downlinks paced about 63 ms apart, 150 take about ten seconds.
        [{"slug": "it-fault", "region": "US915", "dr": 13, "nodes": NODES, "eui_prefix": "70b3d57ee0"}],
        env={
            "DELIVERY_SEND_TIMEOUT_S": "12",
            "DELIVERY_REPORT_TIMEOUT_S": "12",
            "DELIVERY_RETRY_BACKOFF_S": "0.5",
            "DELIVERY_RETRY_BACKOFF_MAX_S": "2",
            "DELIVERY_MAX_ATTEMPTS": "20",
            "LISTENER_SESSION_LOSS_GRACE_S": "3",
        },
        # Real air time, and reports 0.2 s after the transmission: some are on their way at the kill.
        simulator=["--airtime-scale", "1", "--report-delay", "0.2", "--alive-interval", "0"]
        + ["--region", "US915", "--data-rate", "13"],
    ).start()
    yield running
    running.stop()


def rows(platform, pk):
    status, body = platform.api("GET", f"/api/v1/configurations/{pk}/")
    assert status == 200
    return body["node_configurations"]


def test_a_broker_killed_for_four_seconds_mid_run_loses_no_outcome(platform):
    status, created = platform.api(
        "POST",
        "/api/v1/configurations/",
        {
            "testbed": "it-fault",
            "modulation": "pwm",
            "nodes": platform.nodes["it-fault"],
            "frequency_hz": 2000,
            "duty_cycle_pct": 40,
            "step": {"frequency_hz": 1},
        },
    )
    assert status == 201, created
    wait_until(
        lambda: sum(row["state"] != "queued" for row in rows(platform, created["id"])) >= NODES // 2,
        30,
        interval=0.05,
        what="half the downlinks",
    )
    platform.mosquitto.stop()
    time.sleep(4)
    platform.mosquitto.start()
    done = wait_until(
        lambda: (found := rows(platform, created["id"]))
        and all(r["state"] in ("applied", "failed") for r in found)
        and found,
        45,
        interval=0.5,
        what="every row to finish",
    )
    states = collections.Counter(row["state"] for row in done)
    failed = collections.Counter(row["reason"] for row in done if row["state"] == "failed")
    assert states == {"applied": NODES}, failed
