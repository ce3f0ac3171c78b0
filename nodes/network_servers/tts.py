"""The Things Stack v3: MQTT topics and JSON, and its HTTP API for devices.

A testbed's application id is ``app@tenant`` as in the MQTT topics
(``v3/{app}@{tenant}/devices/{device_id}/…``); the HTTP API uses ``app``. Devices
are named ``{TTS_DEVICE_ID_PREFIX}{dev_eui}`` (``eui-70b3…``, the console's
default). The Things Stack keeps a device in four servers; creating registers it
in the Identity, Join, Network and Application Servers in that order, deleting
goes the other way, and a failed creation undoes the steps already done.

Our downlink id travels as a correlation id ``vlp:downlink:{uuid}``, which The
Things Stack echoes in ``down/sent``, ``down/ack``, ``down/nack`` and ``down/failed``.
"""

from __future__ import annotations

import base64
import binascii
import datetime as dt
import json
import re
import uuid
from typing import Any

import requests

from nodes.network_servers.base import (
    Device,
    DeviceRefused,
    Event,
    EventKind,
    MalformedEvent,
    NetworkServer,
    NetworkServerUnavailable,
)

_EVENT_TOPIC = re.compile(
    r"^v3/([^/#+]+)/devices/([^/#+]+)/(up|join|down/queued|down/sent|down/ack|down/nack|down/failed)$"
)
# LoRaWAN 1.0.x devices without a JoinEUI (AppEUI) use zeros; the Join Server refuses none at all.
DEFAULT_JOIN_EUI = "0000000000000000"
_CORRELATION = "vlp:downlink:"
_HEX16 = re.compile(r"^[0-9a-fA-F]{16}$")


def _correlated_downlink(ids) -> uuid.UUID | None:
    for value in ids or []:
        if isinstance(value, str) and value.startswith(_CORRELATION):
            try:
                return uuid.UUID(value[len(_CORRELATION) :])
            except ValueError:
                return None
    return None


def _timestamp(value) -> dt.datetime | None:
    if not isinstance(value, str):
        return None
    try:
        # The Things Stack writes nanoseconds; Python keeps microseconds.
        text = re.sub(r"(\.\d{6})\d+", r"\1", value.replace("Z", "+00:00"))
        return dt.datetime.fromisoformat(text)
    except ValueError:
        return None


class TheThingsStack(NetworkServer):
    name = "tts"

    def __init__(
        self,
        *,
        api_url: str,
        api_key: str,
        frequency_plan_id: str = "EU_863_870_TTN",
        lorawan_version: str = "MAC_V1_0_3",
        lorawan_phy_version: str = "PHY_V1_0_3_REV_A",
        device_id_prefix: str = "eui-",
        timeout_s: float = 10.0,
    ):
        self.api_url = api_url.rstrip("/")
        self.api_key = api_key
        self.frequency_plan_id = frequency_plan_id
        self.lorawan_version = lorawan_version
        self.lorawan_phy_version = lorawan_phy_version
        self.device_id_prefix = device_id_prefix
        self.timeout_s = timeout_s
        self.session = requests.Session()
        self.session.headers.update({"Authorization": f"Bearer {api_key}", "Accept": "application/json"})

    def device_id(self, dev_eui: str) -> str:
        return f"{self.device_id_prefix}{dev_eui}"

    # --- MQTT formats

    def downlink(self, application_id, dev_eui, downlink_id, fport, payload, *, expires_at=None):
        # The Things Stack's ApplicationDownlink has no expiry: a downlink it has not sent
        # by the platform's send timeout is failed here and may still go out (docs/mqtt-topics.md).
        topic = f"v3/{application_id}/devices/{self.device_id(dev_eui)}/down/push"
        message = {
            "downlinks": [
                {
                    "f_port": fport,
                    "frm_payload": base64.b64encode(bytes(payload)).decode("ascii"),
                    "priority": "NORMAL",
                    "correlation_ids": [f"{_CORRELATION}{downlink_id}"],
                }
            ]
        }
        return topic, json.dumps(message, separators=(",", ":")).encode()

    def event_filters(self, application_id):
        return [f"v3/{application_id}/devices/+/{kind}" for kind in ("up", "join", "down/#")]

    def console_prefix(self, application_id):
        return f"v3/{application_id}/"

    def is_command_topic(self, topic):
        # v3/{application_id}/devices/{device_id}/down/{push|replace}
        levels = topic.split("/")
        return (
            len(levels) == 6
            and levels[0] == "v3"
            and levels[2] == "devices"
            and levels[4] == "down"
            and levels[5] in ("push", "replace")
        )

    def parse_event(self, topic, payload):
        match = _EVENT_TOPIC.match(topic)
        if match is None:
            return None
        application_id, device_id, kind = match.groups()
        guessed = device_id.removeprefix(self.device_id_prefix)
        known = {"application_id": application_id, "dev_eui": guessed.lower() if _HEX16.match(guessed) else ""}
        try:
            body = json.loads(bytes(payload).decode("utf-8"))
        except (UnicodeDecodeError, ValueError, RecursionError) as exc:
            raise MalformedEvent(f"not JSON: {str(exc)[:200]}", **known) from None
        if not isinstance(body, dict):
            raise MalformedEvent("a The Things Stack event is a JSON object", **known)
        ids = body.get("end_device_ids") if isinstance(body.get("end_device_ids"), dict) else {}
        dev_eui = ids.get("dev_eui") or known["dev_eui"]
        if not isinstance(dev_eui, str) or not _HEX16.match(dev_eui):
            raise MalformedEvent(f"no valid dev_eui for device {device_id}", **known)
        dev_eui = dev_eui.lower()
        known["dev_eui"] = dev_eui
        time = _timestamp(body.get("received_at"))
        common = {"application_id": application_id, "dev_eui": dev_eui, "time": time}
        correlation = body.get("correlation_ids") if isinstance(body.get("correlation_ids"), list) else []
        event_id = next((c for c in correlation if isinstance(c, str) and c.startswith("as:up:")), "")

        if kind == "up":
            up = self._section(body, "uplink_message", known)
            fport = up.get("f_port", 0)
            fcnt = up.get("f_cnt", 0)
            if not isinstance(fport, int) or not isinstance(fcnt, int) or isinstance(fport, bool):
                raise MalformedEvent("f_port and f_cnt must be integers", **known)
            return Event(
                EventKind.UP,
                **common,
                event_id=event_id,
                fport=fport,
                fcnt=fcnt,
                data=self._bytes(up.get("frm_payload", ""), known),
                simulated=body.get("simulated") is True,
            )
        if kind == "join":
            join = self._section(body, "join_accept", known)
            return Event(
                EventKind.JOIN,
                **common,
                event_id=event_id,
                dev_addr=str(ids.get("dev_addr", "")),
                context={"session_key_id": str(join.get("session_key_id", ""))},
            )
        if kind == "down/queued":
            queued = self._section(body, "downlink_queued", known)
            downlink_id = _correlated_downlink(queued.get("correlation_ids"))
            if downlink_id is None:
                return None  # a downlink someone else queued
            return Event(EventKind.QUEUED, **common, downlink_id=downlink_id)
        if kind == "down/sent":
            sent = self._section(body, "downlink_sent", known)
            downlink_id = _correlated_downlink(sent.get("correlation_ids"))
            if downlink_id is None:
                return None  # a downlink someone else queued
            return Event(EventKind.TXACK, **common, downlink_id=downlink_id)
        if kind in ("down/ack", "down/nack"):
            section = self._section(body, "downlink_ack" if kind == "down/ack" else "downlink_nack", known)
            return Event(
                EventKind.ACK,
                **common,
                downlink_id=_correlated_downlink(section.get("correlation_ids")),
                acknowledged=kind == "down/ack",
            )
        failed = self._section(body, "downlink_failed", known)
        downlink = failed.get("downlink") if isinstance(failed.get("downlink"), dict) else {}
        error = failed.get("error") if isinstance(failed.get("error"), dict) else {}
        return Event(
            EventKind.LOG,
            **common,
            downlink_id=_correlated_downlink(downlink.get("correlation_ids")),
            level="ERROR",
            code=str(error.get("name", "DOWNLINK_FAILED")).upper(),
            description=str(error.get("message_format", "") or error.get("name", "downlink failed")),
            context={"namespace": str(error.get("namespace", ""))},
        )

    @staticmethod
    def _section(body: dict, key: str, known) -> dict:
        value = body.get(key)
        if not isinstance(value, dict):
            raise MalformedEvent(f"no {key} object in the event", **known)
        return value

    @staticmethod
    def _bytes(value, known) -> bytes:
        if not isinstance(value, str):
            raise MalformedEvent("frm_payload must be a base64 string", **known)
        try:
            return base64.b64decode(value, validate=True)
        except (binascii.Error, ValueError):
            raise MalformedEvent("frm_payload is not valid base64", **known) from None

    # --- device management over the HTTP API

    @staticmethod
    def _app(application_id: str) -> str:
        return application_id.split("@", 1)[0]

    def _request(self, method: str, path: str, what: str, *, body: dict | None = None, missing_ok=False):
        url = f"{self.api_url}/api/v3/{path}"
        try:
            response = self.session.request(method, url, json=body, timeout=self.timeout_s)
        except requests.RequestException as exc:
            raise NetworkServerUnavailable(
                f"The Things Stack at {self.api_url} did not answer ({what}): {exc}"
            ) from None
        if response.status_code == 404 and missing_ok:
            return None
        if response.status_code >= 500:
            raise NetworkServerUnavailable(
                f"The Things Stack failed to {what}: HTTP {response.status_code} {self._message(response)}"
            )
        if response.status_code >= 400:
            raise DeviceRefused(
                f"The Things Stack refused to {what}: HTTP {response.status_code} {self._message(response)}"
            )
        return response.json() if response.content else {}

    @staticmethod
    def _message(response) -> str:
        try:
            body = response.json()
        except ValueError:
            return response.text[:200]
        return str(body.get("message") or body.get("error") or "")[:200] if isinstance(body, dict) else ""

    def _ids(self, device: Device) -> dict[str, Any]:
        ids = {
            "device_id": self.device_id(device.dev_eui),
            "dev_eui": device.dev_eui.upper(),
            "application_ids": {"application_id": self._app(device.application_id)},
            "join_eui": (device.join_eui or DEFAULT_JOIN_EUI).upper(),
        }
        return ids

    def create_device(self, device: Device, app_key: str) -> None:
        app, device_id = self._app(device.application_id), self.device_id(device.dev_eui)
        host = self.api_url.split("://", 1)[-1]
        ids = self._ids(device)
        path = f"applications/{app}/devices/{device_id}"
        steps = [
            (
                "POST",
                f"applications/{app}/devices",
                {
                    "end_device": {
                        "ids": ids,
                        "name": device.name,
                        "description": device.description,
                        "network_server_address": host,
                        "application_server_address": host,
                        "join_server_address": host,
                    },
                    # CreateEndDeviceRequest has no field mask: the Identity Server stores what is given.
                },
                "register the device in the Identity Server",
                f"{path}",
            ),
            (
                "PUT",
                f"js/{path}",
                {
                    "end_device": {
                        "ids": ids,
                        "network_server_address": host,
                        "application_server_address": host,
                        "root_keys": {"app_key": {"key": app_key.upper()}},
                    },
                    "field_mask": {
                        "paths": ["network_server_address", "application_server_address", "root_keys.app_key.key"]
                    },
                },
                "store the device's AppKey in the Join Server",
                f"js/{path}",
            ),
            (
                "PUT",
                f"ns/{path}",
                {
                    "end_device": {
                        "ids": ids,
                        "frequency_plan_id": self.frequency_plan_id,
                        "lorawan_version": self.lorawan_version,
                        "lorawan_phy_version": self.lorawan_phy_version,
                        "supports_join": True,
                        "supports_class_c": True,
                    },
                    "field_mask": {
                        "paths": [
                            "frequency_plan_id",
                            "lorawan_version",
                            "lorawan_phy_version",
                            "supports_join",
                            "supports_class_c",
                        ]
                    },
                },
                "register the device in the Network Server",
                f"ns/{path}",
            ),
            (
                "PUT",
                f"as/{path}",
                {"end_device": {"ids": ids}, "field_mask": {"paths": []}},
                "register the device in the Application Server",
                f"as/{path}",
            ),
        ]
        done: list[str] = []
        try:
            for method, step_path, body, what, undo_path in steps:
                self._request(method, step_path, what, body=body)
                done.append(undo_path)
        except Exception:
            for undo_path in reversed(done):
                try:
                    self._request("DELETE", undo_path, "undo a partial device creation", missing_ok=True)
                except Exception:  # best effort: the original error is the one to report
                    pass
            raise

    def delete_device(self, application_id: str, dev_eui: str) -> bool:
        path = f"applications/{self._app(application_id)}/devices/{self.device_id(dev_eui)}"
        found = False
        for prefix, server in (("as/", "Application"), ("ns/", "Network"), ("js/", "Join"), ("", "Identity")):
            answer = self._request(
                "DELETE", prefix + path, f"delete the device from the {server} Server", missing_ok=True
            )
            found = found or answer is not None
        return found

    def get_device(self, application_id: str, dev_eui: str) -> dict | None:
        path = f"applications/{self._app(application_id)}/devices/{self.device_id(dev_eui)}"
        return self._request("GET", path, "read the device", missing_ok=True)
