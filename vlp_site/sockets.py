"""The WebSocket answer to a path no route has: closed with 4404, as HTTP says 404."""

from channels.generic.websocket import AsyncWebsocketConsumer

CLOSE_NOT_FOUND = 4404


class NotFoundConsumer(AsyncWebsocketConsumer):
    async def connect(self):
        await self.close(code=CLOSE_NOT_FOUND)
