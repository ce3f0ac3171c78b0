"""Pacing class C downlinks by the gateway's duty-cycle budget.

A testbed's nodes share one gateway, and class C downlinks go out on RX2 (EU868:
869.525 MHz at DR0 = SF12/125 kHz, where a transmitter may be on 10 % of the time).
A downlink of ``T`` ms therefore reserves the gateway for ``T / duty_cycle`` ms
(plus ``PACING_GUARD_MS``): the next one may start only after that. Each node
configuration gets its slot — its ``expected_send_at`` — when it is planned, so a
100-node configuration is spread over the time the gateway needs rather than dumped
on it, and the API can tell when the whole configuration will be through.

Per-transmission spacing is the conservative reading of the duty-cycle rule (ETSI
EN 300 220 averages over an hour); it never overruns the budget. Callers hold the
testbed's schedule lock (``lock_schedule``) while they reserve slots, so two
requests never take the same one.
"""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass

from django.conf import settings
from django.db import connection
from django.utils import timezone

from configs import airtime
from configs.choices import State
from configs.models import NodeConfiguration
from nodes.models import Testbed


class PayloadTooLarge(ValueError):
    """A payload that the testbed's downlink data rate cannot carry."""


@dataclass(frozen=True)
class Slot:
    """One downlink's place in the gateway's schedule."""

    send_at: dt.datetime
    airtime_ms: float


def downlink_data_rate(testbed: Testbed) -> airtime.DataRate:
    """The testbed's RX2 data rate, which class C downlinks use."""
    return airtime.region(testbed.region).data_rate(testbed.rx2_data_rate)


def duty_cycle(testbed: Testbed) -> float:
    """The fraction of time the testbed's gateway may transmit on RX2 (1.0: no duty-cycle rule)."""
    return airtime.region(testbed.region).rx2_duty_cycle


def check_payload_size(testbed: Testbed, length: int) -> None:
    """Refuse a payload longer than the testbed's downlink data rate allows (51 bytes at EU868 DR0)."""
    rate = downlink_data_rate(testbed)
    if length > rate.max_payload_bytes:
        raise PayloadTooLarge(
            f"a {length}-byte payload exceeds the {rate.max_payload_bytes}-byte maximum of {testbed.region} {rate}"
        )


def spacing(testbed: Testbed, airtime_ms: float) -> dt.timedelta:
    """How long a downlink of ``airtime_ms`` keeps the gateway from sending the next one."""
    return dt.timedelta(milliseconds=airtime_ms / duty_cycle(testbed) + settings.PACING_GUARD_MS)


# The latest planned downlink of a testbed that still holds its slot. Raw SQL: it runs in
# every POST's transaction, and the queryset it replaces (a join, an exclude and an
# ordering) took about 1 ms of CPU per request to build and compile.
_LAST_SLOT_SQL = """
SELECT r.id, r.expected_send_at, r.airtime_ms
FROM configs_nodeconfiguration r JOIN configs_configuration c ON c.id = r.configuration_id
WHERE c.testbed_id = %s AND r.expected_send_at IS NOT NULL AND NOT (r.state = %s AND r.published_at IS NULL)
ORDER BY r.expected_send_at DESC, r.id DESC
LIMIT 1
"""


def gateway_free_at(testbed: Testbed) -> dt.datetime | None:
    """When the testbed's gateway may start its next downlink, given the slots already taken.

    Slots are taken in order, so the latest planned downlink that still holds its slot
    ends the schedule. A row failed before it was published (cancelled, or refused)
    never used its slot.
    """
    # raw() rather than a bare cursor: it applies the backend's converters (SQLite's
    # datetimes come back aware, as from any queryset).
    last = next(iter(NodeConfiguration.objects.raw(_LAST_SLOT_SQL, [testbed.pk, State.FAILED.value])), None)
    if last is None:
        return None
    return last.expected_send_at + spacing(testbed, last.airtime_ms or 0.0)


def lock_schedule(testbed: Testbed) -> None:
    """Hold the testbed's row lock until the transaction ends: planners of one testbed
    take turns. In SQL, not the ORM's ``select_for_update().exists()``, whose compiling
    cost more than the query on every POST. SQLite has no row locks; its write
    transactions (``IMMEDIATE``) already take turns."""
    if connection.features.has_select_for_update:
        with connection.cursor() as cursor:
            cursor.execute("SELECT 1 FROM nodes_testbed WHERE id = %s FOR UPDATE", [testbed.pk])


def plan(testbed: Testbed, payload_lengths: list[int], *, not_before: dt.datetime | None = None) -> list[Slot]:
    """Reserve consecutive slots for downlinks of the given payload lengths, in order.

    The caller must hold the testbed's row lock and save the slots before releasing it.
    """
    rate = downlink_data_rate(testbed)
    start = max(filter(None, [timezone.now(), not_before, gateway_free_at(testbed)]))
    slots = []
    for length in payload_lengths:
        check_payload_size(testbed, length)
        ms = rate.downlink_airtime_ms(length)
        slots.append(Slot(start, ms))
        start = start + spacing(testbed, ms)
    return slots


def expected_completion(rows) -> dt.datetime | None:
    """When the last of ``rows`` (node configurations) is expected on air and through."""
    ends = [
        row.expected_send_at + dt.timedelta(milliseconds=row.airtime_ms or 0.0)
        for row in rows
        if row.expected_send_at is not None and row.state != State.FAILED
    ]
    return max(ends, default=None)
