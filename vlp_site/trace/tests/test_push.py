"""group_send from synchronous code: one long-lived loop for networked layers."""

import asyncio
import threading
import time

from channels.layers import InMemoryChannelLayer

from vlp_site.trace import push


def reraise(exc):
    raise exc


class RecordingLayer:
    """A networked layer's interface: records the loop and thread each send ran in."""

    def __init__(self, fail: Exception | None = None):
        self.sent = []
        self.fail = fail

    async def group_send(self, group, message):
        if self.fail:
            raise self.fail
        self.sent.append((group, message, asyncio.get_running_loop(), threading.current_thread().name))


def test_networked_layers_are_driven_from_one_loop_that_outlives_each_send():
    layer = RecordingLayer()
    push.group_send(layer, "g", {"n": 1}, on_error=reraise)
    push.group_send(layer, "g", {"n": 2}, on_error=reraise)
    # The send is done when group_send returns, and both ran on the same loop (one
    # connection pool), in the push thread rather than the caller's.
    assert [message["n"] for _, message, _, _ in layer.sent] == [1, 2]
    loops = {loop for _, _, loop, _ in layer.sent}
    assert len(loops) == 1 and loops.pop().is_running()
    assert {thread for *_, thread in layer.sent} == {"trace-push"}


def test_a_failed_send_reaches_the_caller():
    heard = []
    push.group_send(RecordingLayer(fail=ConnectionError("redis gone")), "g", {}, on_error=heard.append)
    assert [str(exc) for exc in heard] == ["redis gone"]


def test_a_forked_child_starts_a_loop_of_its_own(monkeypatch):
    layer = RecordingLayer()
    push.group_send(layer, "g", {}, on_error=reraise)
    monkeypatch.setattr(push.os, "getpid", lambda: -1)  # as if this were a child after fork
    push.group_send(layer, "g", {}, on_error=reraise)
    assert layer.sent[0][2] is not layer.sent[1][2]


def test_the_in_memory_layer_is_sent_to_from_the_callers_side():
    layer = InMemoryChannelLayer()

    async def receive():
        channel = await layer.new_channel()
        await layer.group_add("g", channel)
        return channel

    channel = asyncio.run(receive())
    push.group_send(layer, "g", {"type": "x"}, on_error=reraise)
    assert asyncio.run(layer.receive(channel)) == {"type": "x"}


class SlowLayer(RecordingLayer):
    async def group_send(self, group, message):
        await asyncio.sleep(0.2)
        await super().group_send(group, message)


def test_inside_overlapped_the_wait_moves_to_the_end_of_the_block():
    layer = SlowLayer()
    with push.overlapped():
        started = time.monotonic()
        push.group_send(layer, "g", {"n": 1}, on_error=reraise)
        assert time.monotonic() - started < 0.15 and layer.sent == []
    assert [message["n"] for _, message, _, _ in layer.sent] == [1]
    push.group_send(layer, "g", {"n": 2}, on_error=reraise)  # outside: waits again
    assert len(layer.sent) == 2


def test_a_failed_send_inside_overlapped_is_heard_when_the_block_ends():
    heard = []
    with push.overlapped():
        push.group_send(RecordingLayer(fail=ConnectionError("redis gone")), "g", {}, on_error=heard.append)
        assert heard == []
    assert [str(exc) for exc in heard] == ["redis gone"]
