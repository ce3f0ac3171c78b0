"""The live trace: ``ws/testbeds/{slug}/trace/``."""

from __future__ import annotations

from channels.db import database_sync_to_async
from django.conf import settings

from nodes.choices import Role
from nodes.sockets.access import TestbedSocket
from vlp_site.trace.models import TraceEvent
from vlp_site.trace.services import group_name, serialize_event


class TraceConsumer(TestbedSocket):
    """Sends the latest persisted events on connect, then every new one as it is emitted.

    Only authenticated members of the testbed (or staff) are accepted; anyone
    else is refused at connect, without learning whether the testbed exists. A
    member who loses the testbed is disconnected (``TestbedSocket``).
    """

    required_role = Role.VIEWER
    group: str | None = None

    async def connect(self):
        if not await self.accept_if_allowed():
            return
        # Join before reading the backlog, so nothing emitted in between is lost.
        self.group = group_name(self.testbed.pk)
        await self.channel_layer.group_add(self.group, self.channel_name)
        for event in await self._backlog(self.testbed):
            await self.send_json({"type": "event", "event": event})

    async def disconnect(self, code):
        if self.group:
            await self.channel_layer.group_discard(self.group, self.channel_name)
        await super().disconnect(code)

    async def receive_json(self, content, **kwargs):
        # The trace is one-way; answer pings so clients can check the link.
        if isinstance(content, dict) and content.get("type") == "ping" and await self.still_allowed():
            await self.send_json({"type": "pong"})

    async def trace_event(self, message):
        await self.send_json({"type": "event", "event": message["event"]})

    async def trace_events(self, message):
        # Several events of one commit (``emit_many``), one frame each, in order.
        for event in message["events"]:
            await self.send_json({"type": "event", "event": event})

    @database_sync_to_async
    def _backlog(self, testbed):
        events = (
            TraceEvent.objects.filter(testbed=testbed)
            .select_related("testbed", "actor")
            .order_by("-time", "-pk")[: settings.TRACE_BACKLOG]
        )
        return [serialize_event(event) for event in reversed(list(events))]
