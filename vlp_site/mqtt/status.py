"""The listeners' broker connection state, kept where every process can read it.

The listener records its state on every change and a heartbeat every few seconds
in the ``shared`` cache (Redis, or files under DATA_DIR on one machine);
``GET /api/v1/broker/`` reads it. A listener whose heartbeat is older than
``STALE_AFTER_S`` is reported as not running.
"""

from __future__ import annotations

import datetime as dt
import os
import socket
import time

from django.core.cache import caches

INDEX_KEY = "mqtt:listeners"
STALE_AFTER_S = 15.0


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
