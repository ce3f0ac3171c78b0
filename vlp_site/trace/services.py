"""emit(): the one way anything records and broadcasts a trace event."""

from __future__ import annotations

import logging
from typing import Any

from channels.layers import get_channel_layer
from django.db import transaction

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
    if actor is not None and not getattr(actor, "is_authenticated", False):
        actor = None
    event = TraceEvent.objects.create(
        testbed=testbed, kind=kind, message=message, level=level, data=data or {}, actor=actor
    )
    logger.log(_LOG_LEVELS.get(level, logging.INFO), "%s %s: %s", testbed.slug, kind, message)
    payload = serialize_event(event)
    transaction.on_commit(lambda: _push(testbed.pk, payload))
    return event


def _push(testbed_id: int, payload: dict[str, Any]) -> None:
    layer = get_channel_layer()
    if layer is None:
        return
    try:
        group_send(layer, group_name(testbed_id), {"type": "trace.event", "event": payload})
    except Exception:  # a dead channel layer must not undo the change the event reports
        logger.exception("could not push trace event %s to the live trace", payload["id"])
