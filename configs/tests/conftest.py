"""Fixtures shared by the delivery tests of the configs app."""

import os

import pytest

from configs import tasks
from configs.services import create_configuration
from simulator.harness import missing_services


def require_integration_services() -> None:
    """Skip a test of the real parts where they are missing; in CI, where they must be there, fail."""
    missing = missing_services()
    if missing:
        if os.environ.get("CI"):
            pytest.fail("integration services missing in CI: " + "; ".join(missing))
        pytest.skip("integration services missing: " + "; ".join(missing))


@pytest.fixture
def scheduled(monkeypatch):
    """Tasks the code schedules, as (pk, eta) instead of messages to a Celery broker."""
    sent = []
    monkeypatch.setattr(tasks, "_send", lambda task, pk, at, producer=None: sent.append((pk, at)))
    return sent


@pytest.fixture
def configuration(testbed, users, nodes):
    """A three-node PWM configuration: 200, 300, 400 Hz at 50 %."""
    return create_configuration(
        testbed=testbed,
        user=users["operator"],
        modulation="pwm",
        nodes=nodes,
        frequency_hz=200,
        duty_cycle_pct=50,
        step={"frequency_hz": 100},
    )
