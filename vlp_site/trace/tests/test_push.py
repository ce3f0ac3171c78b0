"""group_send from synchronous code: one long-lived loop for networked layers."""

import asyncio
import threading

from channels.layers import InMemoryChannelLayer

from vlp_site.trace import push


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
    push.group_send(layer, "g", {"n": 1})
    push.group_send(layer, "g", {"n": 2})
    # The send is done when group_send returns, and both ran on the same loop (one
    # connection pool), in the push thread rather than the caller's.
    assert [message["n"] for _, message, _, _ in layer.sent] == [1, 2]
    loops = {loop for _, _, loop, _ in layer.sent}
    assert len(loops) == 1 and loops.pop().is_running()
    assert {thread for *_, thread in layer.sent} == {"trace-push"}


def test_a_failed_send_reaches_the_caller():
    try:
        push.group_send(RecordingLayer(fail=ConnectionError("redis gone")), "g", {})
    except ConnectionError as exc:
        assert "redis gone" in str(exc)
    else:
        raise AssertionError("the error was swallowed")


def test_a_forked_child_starts_a_loop_of_its_own(monkeypatch):
    layer = RecordingLayer()
    push.group_send(layer, "g", {})
    monkeypatch.setattr(push.os, "getpid", lambda: -1)  # as if this were a child after fork
    push.group_send(layer, "g", {})
    assert layer.sent[0][2] is not layer.sent[1][2]


def test_the_in_memory_layer_is_sent_to_from_the_callers_side():
    layer = InMemoryChannelLayer()

    async def receive():
        channel = await layer.new_channel()
        await layer.group_add("g", channel)
        return channel

    channel = asyncio.run(receive())
    push.group_send(layer, "g", {"type": "x"})
    assert asyncio.run(layer.receive(channel)) == {"type": "x"}
