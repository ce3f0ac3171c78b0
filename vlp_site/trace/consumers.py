"""The live trace: ``ws/testbeds/{slug}/trace/``."""

from __future__ import annotations

from channels.db import database_sync_to_async
from channels.generic.websocket import AsyncJsonWebsocketConsumer
from django.conf import settings

from nodes.access import visible_testbeds
from vlp_site.trace.models import TraceEvent
from vlp_site.trace.services import group_name, serialize_event

# Close codes in the 4000–4999 range are ours; browsers show them to the page.
CLOSE_NOT_ALLOWED = 4403


class TraceConsumer(AsyncJsonWebsocketConsumer):
    """Sends the latest persisted events on connect, then every new one as it is emitted.

    Only authenticated members of the testbed (or staff) are accepted; anyone
    else is refused at connect, without learning whether the testbed exists.
    """

    group: str | None = None

    async def connect(self):
        testbed = await self._testbed()
        if testbed is None:
            await self.close(code=CLOSE_NOT_ALLOWED)
            return
        # Join before reading the backlog, so nothing emitted in between is lost.
        self.group = group_name(testbed.pk)
        await self.channel_layer.group_add(self.group, self.channel_name)
        await self.accept()
        for event in await self._backlog(testbed):
            await self.send_json({"type": "event", "event": event})

    async def disconnect(self, code):
        if self.group:
            await self.channel_layer.group_discard(self.group, self.channel_name)

    async def receive_json(self, content, **kwargs):
        # The trace is one-way; answer pings so clients can check the link.
        if isinstance(content, dict) and content.get("type") == "ping":
            await self.send_json({"type": "pong"})

    async def trace_event(self, message):
        await self.send_json({"type": "event", "event": message["event"]})

    async def trace_events(self, message):
        # Several events of one commit (``emit_many``), one frame each, in order.
        for event in message["events"]:
            await self.send_json({"type": "event", "event": event})

    @database_sync_to_async
    def _testbed(self):
        user = self.scope.get("user")
        slug = self.scope["url_route"]["kwargs"]["slug"]
        return visible_testbeds(user).filter(slug=slug).first()

    @database_sync_to_async
    def _backlog(self, testbed):
        events = (
            TraceEvent.objects.filter(testbed=testbed)
            .select_related("testbed", "actor")
            .order_by("-time", "-pk")[: settings.TRACE_BACKLOG]
        )
        return [serialize_event(event) for event in reversed(list(events))]
