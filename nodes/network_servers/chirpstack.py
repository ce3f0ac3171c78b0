"""ChirpStack v4: MQTT integration (default topic templates) and the gRPC device API.

Events arrive on ``application/{application_id}/device/{dev_eui}/event/{kind}`` as
protobuf JSON (camelCase, bytes in base64); we parse them with the ``chirpstack-api``
package's ``integration`` messages, whether or not default-valued fields are written,
ignoring fields newer ChirpStack versions add. Downlinks go to ``…/command/down``
with an ``expiresAt``. A command ChirpStack cannot queue (malformed, unknown device)
gets no answer on MQTT at all, only a line in ChirpStack's own log: its row fails by
the platform's send timeout. What happens to a queued downlink comes as events:
``txack``, ``ack``, and ``log`` with a code — ``DOWNLINK_GATEWAY`` is not final
(ChirpStack keeps the queue item and tries again), ``EXPIRED`` is.
"""

from __future__ import annotations

import base64
import datetime as dt
import json
import re
import uuid
from functools import cached_property

import grpc
from chirpstack_api import api, integration
from google.protobuf import json_format

from nodes.network_servers.base import (
    Device,
    DeviceRefused,
    Event,
    EventKind,
    MalformedEvent,
    NetworkServer,
    NetworkServerUnavailable,
    NotConfigured,
)

_EVENT_TOPIC = re.compile(r"^application/([^/#+]+)/device/([0-9A-Fa-f]{16})/event/([a-z]+)$")
_MESSAGES = {
    EventKind.UP: integration.UplinkEvent,
    EventKind.JOIN: integration.JoinEvent,
    EventKind.ACK: integration.AckEvent,
    EventKind.TXACK: integration.TxAckEvent,
    EventKind.LOG: integration.LogEvent,
    EventKind.STATUS: integration.StatusEvent,
}
# Protobuf JSON bytes: standard or URL-safe base64, padding optional; protobuf itself lets junk through.
_BASE64 = re.compile(r"^(?:[A-Za-z0-9+/\-_]{4})*(?:[A-Za-z0-9+/\-_]{2,3})?={0,2}$")
_UNAVAILABLE = {grpc.StatusCode.UNAVAILABLE, grpc.StatusCode.DEADLINE_EXCEEDED, grpc.StatusCode.CANCELLED}


class ChirpStackFormats(NetworkServer):
    """ChirpStack's MQTT topics and JSON (shared with the virtual network server)."""

    name = "chirpstack"

    def downlink(self, application_id, dev_eui, downlink_id, fport, payload, *, expires_at=None):
        topic = f"application/{application_id}/device/{dev_eui}/command/down"
        message = {
            "id": str(downlink_id),
            "devEui": dev_eui,
            "confirmed": False,
            "fPort": fport,
            "data": base64.b64encode(bytes(payload)).decode("ascii"),
        }
        if expires_at is not None:
            # DownlinkCommand.expires_at, a protobuf Timestamp: RFC 3339 in UTC.
            message["expiresAt"] = expires_at.astimezone(dt.UTC).isoformat().replace("+00:00", "Z")
        return topic, json.dumps(message, separators=(",", ":")).encode()

    def event_filters(self, application_id):
        return [f"application/{application_id}/device/+/event/+"]

    def console_prefix(self, application_id):
        return f"application/{application_id}/"

    def is_command_topic(self, topic):
        # application/{application_id}/device/{dev_eui}/command/down: ChirpStack v4's only command
        levels = topic.split("/")
        return (
            len(levels) == 6
            and levels[0] == "application"
            and levels[2] == "device"
            and levels[4:]
            == [
                "command",
                "down",
            ]
        )

    def parse_event(self, topic, payload):
        match = _EVENT_TOPIC.match(topic)
        if match is None:
            return None
        application_id, dev_eui, kind_name = match.group(1), match.group(2).lower(), match.group(3)
        try:
            kind = EventKind(kind_name)
        except ValueError:
            return None  # location, integration, …: events we do not use
        if kind not in _MESSAGES:
            return None  # a kind of another network server's (queued): ChirpStack has no such event
        known = {"application_id": application_id, "dev_eui": dev_eui}
        try:
            body = json.loads(bytes(payload).decode("utf-8"))
            if not isinstance(body, dict):
                raise ValueError("an event is a JSON object")
            data = body.get("data", "")
            if not isinstance(data, str) or not _BASE64.match(data):
                raise ValueError("data is not base64")
            message = json_format.ParseDict(body, _MESSAGES[kind](), ignore_unknown_fields=True)
        except (UnicodeDecodeError, json_format.ParseError, ValueError, TypeError, RecursionError) as exc:
            raise MalformedEvent(f"not a ChirpStack {kind} event: {_short(exc)}", **known) from None
        if message.HasField("device_info"):
            info = message.device_info
            if info.dev_eui and info.dev_eui.lower() != dev_eui:
                raise MalformedEvent(f"deviceInfo.devEui {info.dev_eui} differs from the topic's {dev_eui}", **known)
            if info.application_id and info.application_id != application_id:
                raise MalformedEvent(
                    f"deviceInfo.applicationId {info.application_id} differs from the topic's {application_id}",
                    **known,
                )
        time = message.time.ToDatetime(tzinfo=dt.UTC) if message.HasField("time") else None
        common = {"kind": kind, "application_id": application_id, "dev_eui": dev_eui, "time": time}
        if kind is EventKind.UP:
            return Event(
                **common,
                event_id=message.deduplication_id,
                fport=message.f_port,
                data=bytes(message.data),
                fcnt=message.f_cnt,
                dev_addr=message.dev_addr,
            )
        if kind is EventKind.JOIN:
            return Event(**common, event_id=message.deduplication_id, dev_addr=message.dev_addr)
        if kind is EventKind.ACK:
            return Event(
                **common,
                event_id=message.deduplication_id,
                downlink_id=_downlink_id(message.queue_item_id, known),
                acknowledged=message.acknowledged,
            )
        if kind is EventKind.TXACK:
            downlink_id = _downlink_id(message.queue_item_id, known)
            if downlink_id is None:
                raise MalformedEvent("txack without a queueItemId", **known)
            return Event(**common, downlink_id=downlink_id, context={"gateway_id": message.gateway_id})
        if kind is EventKind.LOG:
            context = dict(message.context)
            return Event(
                **common,
                downlink_id=_downlink_id(context.get("queue_item_id", ""), known),
                level=integration.LogLevel.Name(message.level),
                code=integration.LogCode.Name(message.code),
                description=message.description,
                context=context,
            )
        return Event(
            **common,
            event_id=message.deduplication_id,
            context={
                "margin": str(message.margin),
                "battery_level": "" if message.battery_level_unavailable else f"{message.battery_level:g}",
                "external_power_source": str(message.external_power_source).lower(),
            },
        )


def _downlink_id(value: str, known) -> uuid.UUID | None:
    if not value:
        return None
    try:
        return uuid.UUID(value)
    except ValueError:
        raise MalformedEvent(f"queueItemId {value[:40]!r} is not a UUID", **known) from None


def _short(exc: Exception) -> str:
    text = str(exc) or exc.__class__.__name__
    return text if len(text) <= 200 else text[:200] + "…"


class ChirpStack(ChirpStackFormats):
    """ChirpStack v4 with its gRPC ``DeviceService``, authorised by an API token."""

    def __init__(self, *, api_url: str, token: str, device_profile_id: str = "", tls: bool = False, timeout_s=10.0):
        self.api_url = api_url.removeprefix("http://").removeprefix("https://").rstrip("/")
        self.token = token
        self.device_profile_id = device_profile_id
        self.tls = tls
        self.timeout_s = timeout_s

    @cached_property
    def _stub(self) -> api.DeviceServiceStub:
        if self.tls:
            channel = grpc.secure_channel(self.api_url, grpc.ssl_channel_credentials())
        else:
            channel = grpc.insecure_channel(self.api_url)
        return api.DeviceServiceStub(channel)

    @property
    def _metadata(self):
        return [("authorization", f"Bearer {self.token}")]

    def _call(self, method: str, request, what: str, *, missing_ok: bool = False):
        """Call a DeviceService method; NOT_FOUND gives None when ``missing_ok``, other errors raise."""
        try:
            return getattr(self._stub, method)(request, metadata=self._metadata, timeout=self.timeout_s)
        except grpc.RpcError as exc:
            code, details = exc.code(), exc.details() or ""
            if code == grpc.StatusCode.NOT_FOUND and missing_ok:
                return None
            if code in _UNAVAILABLE:
                raise NetworkServerUnavailable(
                    f"ChirpStack at {self.api_url} did not answer ({what}): {code.name.lower()}"
                ) from None
            if code in (grpc.StatusCode.UNAUTHENTICATED, grpc.StatusCode.PERMISSION_DENIED):
                raise DeviceRefused(f"ChirpStack refused the API token ({what}): {details or code.name}") from None
            if code == grpc.StatusCode.ALREADY_EXISTS:
                raise DeviceRefused(f"ChirpStack already has this device ({what}): {details}") from None
            raise DeviceRefused(f"ChirpStack refused to {what}: {details or code.name} ({code.name})") from None

    def create_device(self, device: Device, app_key: str) -> None:
        if not self.device_profile_id:
            raise NotConfigured("CHIRPSTACK_DEVICE_PROFILE_ID is not set: ChirpStack needs a device profile")
        self._call(
            "Create",
            api.CreateDeviceRequest(
                device=api.Device(
                    dev_eui=device.dev_eui,
                    name=device.name,
                    description=device.description,
                    application_id=device.application_id,
                    device_profile_id=self.device_profile_id,
                    join_eui=device.join_eui,
                )
            ),
            f"create device {device.dev_eui}",
        )
        try:
            # LoRaWAN 1.0.x: the AppKey goes in nwk_key (ChirpStack's device-keys documentation).
            self._call(
                "CreateKeys",
                api.CreateDeviceKeysRequest(device_keys=api.DeviceKeys(dev_eui=device.dev_eui, nwk_key=app_key)),
                f"set the keys of device {device.dev_eui}",
            )
        except Exception:
            self.delete_device(device.application_id, device.dev_eui)
            raise

    def delete_device(self, application_id: str, dev_eui: str) -> bool:
        request = api.DeleteDeviceRequest(dev_eui=dev_eui)
        return self._call("Delete", request, f"delete device {dev_eui}", missing_ok=True) is not None

    def get_device(self, application_id: str, dev_eui: str) -> dict | None:
        response = self._call("Get", api.GetDeviceRequest(dev_eui=dev_eui), f"read device {dev_eui}", missing_ok=True)
        if response is None:
            return None
        device = response.device
        return {
            "dev_eui": device.dev_eui,
            "name": device.name,
            "application_id": device.application_id,
            "device_profile_id": device.device_profile_id,
            "join_eui": device.join_eui,
        }
