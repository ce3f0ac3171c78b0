"""group_send() for synchronous code: how trace events reach the channel layer.

``async_to_sync(layer.group_send)`` called from a thread with no event loop of its
own (a Celery worker, the MQTT listener, a management command) starts a new event
loop each time — and channels_redis keeps its connections per loop, so every event
opened a new Redis connection: about 2.5 ms an event, on the delivery path.

A networked layer is therefore driven from one long-lived loop per process, in a
daemon thread, so its connection pool lives as long as the process. The caller
still waits for the send to finish: events keep the order they were emitted in,
and a caller that has pushed knows the event is out. Inside ``overlapped()`` the
wait moves to the end of the block, so the caller's next network step (the delivery
task's MQTT publish) travels while the event does.

The in-memory layer is the exception: its queues belong to the loop of the ASGI
server that holds the consumers, which ``async_to_sync`` hops to.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import contextlib
import os
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any

from asgiref.sync import async_to_sync
from channels.layers import InMemoryChannelLayer

SEND_TIMEOUT_S = 5.0

_lock = threading.Lock()
_loop: asyncio.AbstractEventLoop | None = None
_loop_pid: int | None = None
_pending = threading.local()  # the sends started inside this thread's overlapped() block


def group_send(layer, group: str, message: dict[str, Any], *, on_error: Callable[[BaseException], None]) -> None:
    """Send ``message`` to ``group`` on ``layer`` and wait until it is sent; a failure
    goes to ``on_error``. Inside ``overlapped()`` the wait (and ``on_error``) come at
    the end of the block."""
    if isinstance(layer, InMemoryChannelLayer):
        _call(lambda: async_to_sync(layer.group_send)(group, message), on_error)
        return
    future = asyncio.run_coroutine_threadsafe(layer.group_send(group, message), _push_loop())
    pending = getattr(_pending, "sends", None)
    if pending is None:
        _call(lambda: future.result(SEND_TIMEOUT_S), on_error)
    else:
        pending.append((future, on_error))


@contextlib.contextmanager
def overlapped() -> Iterator[None]:
    """Start the block's sends at once, and wait for them when it ends. Blocks do not
    nest: an inner one waits with the outer."""
    if getattr(_pending, "sends", None) is not None:
        yield
        return
    sends: list[tuple[concurrent.futures.Future, Callable[[BaseException], None]]] = []
    _pending.sends = sends
    try:
        yield
    finally:
        _pending.sends = None
        deadline = time.monotonic() + SEND_TIMEOUT_S
        for future, on_error in sends:
            _call(lambda future=future: future.result(max(0.0, deadline - time.monotonic())), on_error)


def _call(send: Callable[[], Any], on_error: Callable[[BaseException], None]) -> None:
    try:
        send()
    except Exception as exc:
        on_error(exc)


def _push_loop() -> asyncio.AbstractEventLoop:
    """This process's push loop; a forked child (Celery's prefork pool) starts its own."""
    global _loop, _loop_pid
    with _lock:
        if _loop is None or _loop_pid != os.getpid():
            loop = asyncio.new_event_loop()
            threading.Thread(target=loop.run_forever, name="trace-push", daemon=True).start()
            _loop, _loop_pid = loop, os.getpid()
        return _loop
