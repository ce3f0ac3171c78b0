"""The MQTT test console (thesis 5.6.3, "MQTT TEST"): ``ws/testbeds/{slug}/mqtt/``.

Operators of a testbed subscribe to topic filters and see what arrives, and publish
messages with a QoS (0–2) and the retain flag — through the web process's own broker
connection, so the browser never holds broker credentials. Everything stays below
the testbed's console prefix (``MQTT_CONSOLE_PREFIX``, by default the network
server's topics of the testbed's application), and every subscribe, unsubscribe and
publish is traced.

Client → server (JSON): ``{"type": "subscribe", "filter": …}``, ``{"type":
"unsubscribe", "filter": …}``, ``{"type": "publish", "topic": …, "payload": …,
"encoding": "text"|"base64", "qos": 0–2, "retain": bool}``, ``{"type": "ping"}``.
Server → client: ``ready``, ``subscribed``, ``unsubscribed``, ``published``,
``message`` (topic, payload, encoding, qos, retain, received_at), ``dropped``, ``error``.
"""

from __future__ import annotations

import asyncio
import base64
import binascii
import datetime as dt
import uuid

from channels.db import database_sync_to_async
from django.conf import settings

from nodes.choices import Role
from nodes.network_servers import NetworkServerError, get_network_server
from nodes.sockets.access import CLOSE_NOT_ALLOWED, TestbedSocket
from vlp_site.mqtt import topics
from vlp_site.mqtt.connection import BrokerUnavailable, get_connection
from vlp_site.trace.services import emit

MAX_PAYLOAD_BYTES = 64 * 1024
MAX_SUBSCRIPTIONS = 20
QUEUE_SIZE = 1000


def console_prefix(testbed) -> str:
    """The topic prefix the testbed's operators may use in the console."""
    ns = get_network_server()
    application_id = ns.application_id(testbed)
    template = settings.MQTT_CONSOLE_PREFIX
    prefix = (
        template.format(application_id=application_id, testbed=testbed.slug)
        if template
        else ns.console_prefix(application_id)
    )
    if not prefix or "+" in prefix or "#" in prefix:
        raise NetworkServerError(f"MQTT_CONSOLE_PREFIX gives {prefix!r}, which is not a usable topic prefix")
    return prefix if prefix.endswith("/") else prefix + "/"


def example_command_topic(testbed) -> str:
    """A command topic of the testbed's application, to show in the console's messages."""
    ns = get_network_server()
    return ns.downlink(ns.application_id(testbed), "{dev_eui}", uuid.UUID(int=0), 1, b"")[0]


class MqttConsoleConsumer(TestbedSocket):
    """Operators only; the role is checked again before every action, and the socket closes
    when the user's membership changes so that it is lost (``TestbedSocket``)."""

    required_role = Role.OPERATOR
    connection = None
    pump = None

    async def connect(self):
        self.handles: dict[str, int] = {}
        self.queue: asyncio.Queue = asyncio.Queue(maxsize=QUEUE_SIZE)
        self.dropped = 0
        self.loop = asyncio.get_running_loop()
        if not await self.accept_if_allowed():
            return
        try:
            self.prefix = await database_sync_to_async(console_prefix)(self.testbed)
            self.example_command = await database_sync_to_async(example_command_topic)(self.testbed)
        except NetworkServerError as exc:
            await self.send_json({"type": "error", "message": str(exc)})
            await self.close(code=CLOSE_NOT_ALLOWED)
            return
        self.connection = await asyncio.to_thread(get_connection)
        self.pump = asyncio.create_task(self._pump())
        await self.send_json(
            {
                "type": "ready",
                "prefix": self.prefix,
                "broker": self.connection.address.display,
                "state": self.connection.state,
            }
        )

    async def disconnect(self, code):
        if self.connection is not None:
            for handle in self.handles.values():
                self.connection.unsubscribe(handle)
            self.handles = {}
        if self.pump is not None:
            self.pump.cancel()
        await super().disconnect(code)

    async def receive_json(self, content, **kwargs):
        if self.connection is None or self.closing or not await self.still_allowed():
            return
        kind = content.get("type") if isinstance(content, dict) else None
        try:
            if kind == "subscribe":
                await self._subscribe(content.get("filter"))
            elif kind == "unsubscribe":
                await self._unsubscribe(content.get("filter"))
            elif kind == "publish":
                await self._publish(content)
            elif kind == "ping":
                await self.send_json({"type": "pong"})
            else:
                await self.send_json({"type": "error", "message": f"unknown message type {kind!r}"})
        except topics.TopicError as exc:
            await self.send_json({"type": "error", "message": str(exc)})

    # --- actions

    async def _subscribe(self, topic_filter):
        topics.check_within(topics.check_filter(topic_filter), self.prefix)
        if topic_filter in self.handles:
            await self.send_json({"type": "subscribed", "filter": topic_filter})
            return
        if len(self.handles) >= MAX_SUBSCRIPTIONS:
            raise topics.TopicError(f"at most {MAX_SUBSCRIPTIONS} subscriptions per console")
        self.handles[topic_filter] = self.connection.subscribe(topic_filter, self._deliver, qos=1)
        await self._trace(
            "mqtt_console.subscribed",
            f"{self.user.username} subscribed to {topic_filter} (MQTT console).",
            {"filter": topic_filter},
        )
        await self.send_json({"type": "subscribed", "filter": topic_filter})

    async def _unsubscribe(self, topic_filter):
        handle = self.handles.pop(topic_filter, None) if isinstance(topic_filter, str) else None
        if handle is None:
            raise topics.TopicError(f"not subscribed to {topic_filter!r}")
        self.connection.unsubscribe(handle)
        await self._trace(
            "mqtt_console.unsubscribed",
            f"{self.user.username} unsubscribed from {topic_filter} (MQTT console).",
            {"filter": topic_filter},
        )
        await self.send_json({"type": "unsubscribed", "filter": topic_filter})

    async def _publish(self, content):
        topic = topics.check_within(topics.check_topic(content.get("topic")), self.prefix)
        # Events are the network server's word about the nodes; published by a person they
        # would forge the platform's state. Only commands (a downlink to queue) may be sent.
        if not get_network_server().is_command_topic(topic):
            raise topics.TopicError(
                f"only the network server's command topics may be published to (for example {self.example_command})"
            )
        qos, retain = content.get("qos", 0), content.get("retain", False)
        if qos not in (0, 1, 2) or isinstance(qos, bool):
            raise topics.TopicError("qos must be 0, 1 or 2")
        if retain is not False:
            # A retained command would be queued again by every network server that reconnects.
            raise topics.TopicError("retained messages cannot be published from the console")
        payload = content.get("payload", "")
        if not isinstance(payload, str):
            raise topics.TopicError("payload must be a string (text, or base64 with encoding 'base64')")
        if content.get("encoding", "text") == "base64":
            try:
                data = base64.b64decode(payload, validate=True)
            except (binascii.Error, ValueError):
                raise topics.TopicError("payload is not valid base64") from None
        else:
            data = payload.encode("utf-8")
        if len(data) > MAX_PAYLOAD_BYTES:
            raise topics.TopicError(f"payload longer than {MAX_PAYLOAD_BYTES} bytes")
        try:
            await asyncio.to_thread(self.connection.publish, topic, data, qos=qos, retain=retain)
        except BrokerUnavailable as exc:
            await self.send_json({"type": "error", "message": str(exc)})
            return
        flags = f"QoS {qos}{', retained' if retain else ''}"
        await self._trace(
            "mqtt_console.published",
            f"{self.user.username} published {len(data)} bytes to {topic} ({flags}, MQTT console).",
            {"topic": topic, "qos": qos, "retain": retain, "bytes": len(data)},
        )
        await self.send_json({"type": "published", "topic": topic, "qos": qos, "retain": retain})

    # --- messages from the broker (paho's thread) to this socket

    def _deliver(self, message):
        self.loop.call_soon_threadsafe(self._enqueue, message)

    def _enqueue(self, message):
        try:
            self.queue.put_nowait(message)
        except asyncio.QueueFull:
            self.dropped += 1

    async def _pump(self):
        while True:
            message = await self.queue.get()
            if self.closing:
                return
            if self.dropped:
                await self.send_json({"type": "dropped", "count": self.dropped})
                self.dropped = 0
            try:
                payload, encoding = message.payload.decode("utf-8"), "text"
            except UnicodeDecodeError:
                payload, encoding = base64.b64encode(message.payload).decode("ascii"), "base64"
            await self.send_json(
                {
                    "type": "message",
                    "topic": message.topic,
                    "payload": payload,
                    "encoding": encoding,
                    "qos": message.qos,
                    "retain": message.retain,
                    "received_at": dt.datetime.fromtimestamp(message.received_at, dt.UTC).isoformat(),
                }
            )

    # --- helpers

    @database_sync_to_async
    def _trace(self, kind, message, data):
        emit(self.testbed, kind, message, actor=self.user, data=data)
