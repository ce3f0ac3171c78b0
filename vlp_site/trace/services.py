"""emit(), emit_many() and emit_if_changed(): the one way anything records and broadcasts trace events."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass
from functools import partial
from typing import Any

from channels.layers import get_channel_layer
from django.db import connection, transaction
from django.utils import timezone

from vlp_site.trace.choices import Level
from vlp_site.trace.models import TraceEvent
from vlp_site.trace.push import group_send

logger = logging.getLogger("vlp.trace")

_LOG_LEVELS = {
    Level.DEBUG: logging.DEBUG,
    Level.INFO: logging.INFO,
    Level.WARNING: logging.WARNING,
    Level.ERROR: logging.ERROR,
}


def group_name(testbed_id: int) -> str:
    """The Channels group of one testbed's live trace."""
    return f"trace.testbed.{testbed_id}"


def serialize_event(event: TraceEvent) -> dict[str, Any]:
    """The JSON shape of an event, shared by the REST API and the WebSocket."""
    return {
        "id": event.pk,
        "testbed": event.testbed.slug,
        "time": event.time.isoformat(),
        "level": event.level,
        "kind": event.kind,
        "message": event.message,
        "data": event.data,
        "actor": event.actor.username if event.actor_id else None,
    }


def emit(
    testbed,
    kind: str,
    message: str,
    *,
    level: str = Level.INFO,
    data: dict[str, Any] | None = None,
    actor=None,
) -> TraceEvent:
    """Persist a trace event and push it to the testbed's live trace.

    The push waits for the surrounding transaction to commit, so a browser never
    sees an event whose change was rolled back.
    """
    return emit_many(testbed, [Event(kind, message, level=level, data=data)], actor=actor)[0]


@dataclass(frozen=True)
class Event:
    """One event for ``emit_many``."""

    kind: str
    message: str
    level: str = Level.INFO
    data: dict[str, Any] | None = None


def emit_many(testbed, events: Sequence[Event], *, actor=None) -> list[TraceEvent]:
    """``emit`` for several events of one testbed: one INSERT and one push, in the given order."""
    if actor is not None and not getattr(actor, "is_authenticated", False):
        actor = None
    rows = [
        TraceEvent(testbed=testbed, kind=e.kind, message=e.message, level=e.level, data=e.data or {}, actor=actor)
        for e in events
    ]
    # One INSERT … RETURNING: the keys on PostgreSQL and SQLite alike; no save() signals,
    # which nothing listens to.
    rows = TraceEvent.objects.bulk_create(rows)
    _announce(testbed, rows)
    return rows


def sql_name(name: str) -> str:
    """A table or column name quoted for SQL (standard double quotes: PostgreSQL and SQLite)."""
    return '"' + name.replace('"', '""') + '"'


def _emit_if_changed_sql() -> str:
    """A change and its event as one statement: the change's RETURNING row, if any, feeds
    the event's INSERT (a data-modifying CTE, PostgreSQL only). The names come from the
    model's ``_meta``."""
    meta = TraceEvent._meta
    names = ("testbed", "time", "level", "kind", "message", "data", "actor")
    columns = ", ".join(sql_name(meta.get_field(name).column) for name in names)
    return (
        "WITH changed AS ({change}){relaxed}\n"
        f"INSERT INTO {sql_name(meta.db_table)} ({columns})\n"
        "SELECT %s, %s, %s, %s, %s, %s, NULL FROM changed{relaxed_join} "
        f"RETURNING {sql_name(meta.pk.column)}"
    )


_EMIT_IF_CHANGED_SQL = _emit_if_changed_sql()
# Commits the statement's own transaction without waiting for its WAL to reach the
# disk (about 1 ms here). Joined to the change's row: a CTE nothing reads never runs.
_RELAXED_CTE = ", relaxed AS (SELECT set_config('synchronous_commit', 'off', true))"


def emit_if_changed(
    change: str, params: Sequence[Any], testbed, event: Event, *, durable: bool = True
) -> TraceEvent | None:
    """Run ``change`` — an ``UPDATE … RETURNING`` of at most one row, in raw SQL — and
    record ``event`` if it changed a row, atomically; the event, or None if nothing changed.

    For a conditional state change on a latency path (the delivery task's claim). On
    PostgreSQL the change and its event are one statement, atomic without a
    transaction block: one round trip instead of four (begin, update, insert,
    commit). Elsewhere they run in a transaction. ``params`` must be prepared for the
    database (``field.get_db_prep_value(value, connection)`` for times).

    ``durable=False`` is for a change whose loss in a crash of the database is
    harmless because it is done again (the claim: the row is queued again and its
    downlink published again, which the node takes as the same configuration). On
    PostgreSQL, outside a transaction block, the statement then commits without
    waiting for the disk (``synchronous_commit`` off for that transaction alone):
    as atomic and at once visible to every other connection, only not yet durable.
    Inside a block it would relax the whole block, so it stays durable there.
    """
    if connection.vendor != "postgresql":
        with transaction.atomic():
            with connection.cursor() as cursor:
                cursor.execute(change, params)
                if cursor.fetchone() is None:
                    return None
            return emit_many(testbed, [event])[0]
    row = TraceEvent(
        testbed=testbed,
        time=timezone.now(),
        kind=event.kind,
        message=event.message,
        level=event.level,
        data=event.data or {},
    )
    meta = TraceEvent._meta
    data = meta.get_field("data").get_db_prep_save(row.data, connection)
    time = meta.get_field("time").get_db_prep_save(row.time, connection)
    relaxed = not durable and not connection.in_atomic_block
    sql = _EMIT_IF_CHANGED_SQL.format(
        change=change, relaxed=_RELAXED_CTE if relaxed else "", relaxed_join=", relaxed" if relaxed else ""
    )
    with connection.cursor() as cursor:
        cursor.execute(
            sql,
            [*params, testbed.pk, time, row.level, row.kind, row.message, data],
        )
        inserted = cursor.fetchone()
    if inserted is None:
        return None
    row.pk = inserted[0]
    row._state.adding = False
    _announce(testbed, [row])
    return row


def _announce(testbed, rows: Sequence[TraceEvent]) -> None:
    # Logged now; pushed to the live trace once the surrounding transaction commits
    # (at once outside one).
    payloads = []
    for event in rows:
        logger.log(_LOG_LEVELS.get(event.level, logging.INFO), "%s %s: %s", testbed.slug, event.kind, event.message)
        payloads.append(serialize_event(event))
    transaction.on_commit(lambda: _push(testbed.pk, payloads))


def _push(testbed_id: int, payloads: list[dict[str, Any]]) -> None:
    layer = get_channel_layer()
    if layer is None:
        return
    # Several events of one commit travel as one channel-layer message (one Redis
    # round trip set instead of one per event); the consumer sends them in order.
    message = (
        {"type": "trace.event", "event": payloads[0]}
        if len(payloads) == 1
        else {"type": "trace.events", "events": payloads}
    )
    ids = [p["id"] for p in payloads]
    # A dead channel layer must not undo the change the event reports: logged, not raised.
    group_send(layer, group_name(testbed_id), message, on_error=partial(_log_failed_push, ids))


def _log_failed_push(ids: list[int], exc: BaseException) -> None:
    logger.error("could not push trace event(s) %s to the live trace", ids, exc_info=exc)
