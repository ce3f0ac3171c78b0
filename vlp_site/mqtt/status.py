"""The listeners' broker connection state, kept where every process can read it.

The listener records its state on every change and a heartbeat every few seconds
in the ``shared`` cache (Redis, or files under DATA_DIR on one machine);
``GET /api/v1/broker/`` and the portal's status indicator read it through
``summary()``. A listener whose heartbeat is older than
``STALE_AFTER_S`` is reported as not running.
"""

from __future__ import annotations

import datetime as dt
import os
import socket
import time

from django.conf import settings
from django.core.cache import caches

from vlp_site.mqtt.connection import parse_mqtt_url

INDEX_KEY = "mqtt:listeners"
STALE_AFTER_S = 15.0

# What only staff see of a listener: where it runs (members see its state and since when).
STAFF_ONLY_FIELDS = ("client_id", "host", "pid")


def _cache():
    return caches["shared"]


def _iso(epoch: float | None) -> str | None:
    return None if epoch is None else dt.datetime.fromtimestamp(epoch, dt.UTC).isoformat()


def record(client_id: str, *, state: str, since: float, detail: str = "") -> None:
    """Store a listener's connection state and heartbeat."""
    cache = _cache()
    cache.set(
        f"mqtt:listener:{client_id}",
        {
            "client_id": client_id,
            "state": state,
            "since": since,
            "detail": detail,
            "heartbeat": time.time(),
            "host": socket.gethostname(),
            "pid": os.getpid(),
        },
        timeout=24 * 3600,
    )
    known = set(cache.get(INDEX_KEY) or [])
    if client_id not in known:
        cache.set(INDEX_KEY, sorted(known | {client_id}), timeout=None)


def forget(client_id: str) -> None:
    _cache().delete(f"mqtt:listener:{client_id}")


def listeners(now: float | None = None) -> list[dict]:
    """Every known listener with its state, newest heartbeat first."""
    now = now or time.time()
    cache = _cache()
    found = []
    for client_id in cache.get(INDEX_KEY) or []:
        entry = cache.get(f"mqtt:listener:{client_id}")
        if not entry:
            continue
        running = now - entry["heartbeat"] <= STALE_AFTER_S
        found.append(
            {
                "client_id": entry["client_id"],
                "running": running,
                "state": entry["state"] if running else "not running",
                "since": _iso(entry["since"] if running else entry["heartbeat"]),
                "detail": entry.get("detail", ""),
                "heartbeat_at": _iso(entry["heartbeat"]),
                "host": entry.get("host", ""),
                "pid": entry.get("pid"),
            }
        )
    return sorted(found, key=lambda item: item["heartbeat_at"] or "", reverse=True)


def visible_to(user) -> bool:
    """Who sees the broker connection at all: staff and members of some testbed."""
    # ``memberships``: the inventory's reverse relation, read without importing the app.
    return bool(user and user.is_authenticated and (user.is_staff or user.memberships.exists()))


def summary(*, staff: bool, now: float | None = None) -> dict:
    """The platform's broker connection in one word, as the API and the portal show it.

    ``state`` is ``connected`` when a running listener holds a connection (``since``:
    the earliest of them), ``disconnected`` when listeners run but none is connected,
    and ``no listener`` when none has reported for ``STALE_AFTER_S``. ``url`` (the
    broker's address without credentials) and the listeners' ``STAFF_ONLY_FIELDS`` are
    given to staff only ('' and left out otherwise).
    """
    found = listeners(now)
    running = [entry for entry in found if entry["running"]]
    connected = [entry for entry in running if entry["state"] == "connected"]
    if connected:
        state, since = "connected", min(entry["since"] for entry in connected)
    elif running:
        state, since = "disconnected", min(entry["since"] for entry in running)
    else:
        state, since = "no listener", found[0]["heartbeat_at"] if found else None
    if not staff:
        found = [{k: v for k, v in entry.items() if k not in STAFF_ONLY_FIELDS} for entry in found]
    return {
        "url": parse_mqtt_url(settings.MQTT_URL).display if staff else "",
        "state": state,
        "since": since,
        "listeners": found,
    }
