"""The virtual network server process: ChirpStack's MQTT side, one gateway per application."""

from __future__ import annotations

import base64
import binascii
import datetime as dt
import heapq
import itertools
import json
import logging
import re
import threading
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from urllib.parse import unquote, urlparse

import paho.mqtt.client as mqtt
from chirpstack_api import common, gw, integration
from google.protobuf import json_format
from paho.mqtt.enums import CallbackAPIVersion

from configs import airtime
from nodes.network_servers.virtual import DEVICE_TOPIC
from simulator.network_server.node import VirtualNode

logger = logging.getLogger("vlp.simulator.network_server")

DOWNLINK_TOPIC = re.compile(r"^application/([^/]+)/device/([0-9a-fA-F]{16})/command/down$")
# The device registry (there is no gRPC API as ChirpStack has): a retained message per
# device, ``{"application_id": …}`` while it exists, empty once it is deleted; written by
# the platform's adapter.
DEVICE_FILTER = DEVICE_TOPIC.format(dev_eui="+")
_DEVICE_TOPIC = re.compile("^" + re.escape(DEVICE_TOPIC).replace(r"\{dev_eui\}", "([0-9a-f]{16})") + "$")
GATEWAY_ID = "0016c001ff1e5a00"


def _expiry(value) -> float | None:
    """A command's ``expiresAt`` (RFC 3339) as a POSIX time; absent or unreadable: never."""
    if not isinstance(value, str):
        return None
    try:
        return dt.datetime.fromisoformat(value.replace("Z", "+00:00")).timestamp()
    except ValueError:
        return None


@dataclass
class Gateway:
    """A class C gateway: one transmission at a time, and (optionally) a duty-cycle budget."""

    free_at: float = 0.0  # end of the current transmission
    next_allowed: float = 0.0  # earliest start the duty cycle allows


@dataclass
class Settings:
    region: str = "EU868"
    data_rate: int = 0
    airtime_scale: float = 0.0  # 1.0 = real LoRa air time, 0 = instant
    report_delay_s: float = 0.0
    alive_interval_s: float = 0.0  # 0 = no periodic alive uplinks
    enforce_duty_cycle: bool = False
    duty_tolerance: float = 0.05


@dataclass(order=True)
class _Job:
    at: float
    seq: int
    action: Callable[[], None] = field(compare=False)


class VirtualNetworkServer:
    """Answers every downlink as ChirpStack and a node running the firmware would.

    ``devices`` maps DevEUI → application id for nodes that exist before any downlink
    (they join at start and send alive uplinks); others appear with their first downlink.
    """

    def __init__(self, mqtt_url: str, settings: Settings | None = None, devices: dict[str, str] | None = None):
        self.settings = settings or Settings()
        self.rate = airtime.region(self.settings.region).data_rate(self.settings.data_rate)
        self.duty = airtime.region(self.settings.region).rx2_duty_cycle
        self.nodes: dict[str, VirtualNode] = {}
        self.applications: dict[str, str] = dict(devices or {})
        self.gateways: dict[str, Gateway] = {}
        self.seen_ids: set[str] = set()
        self.deleted: set[str] = set()  # devices the registry deleted: their downlinks are refused
        self.fcnt: dict[str, int] = {}
        self.counts = {"downlinks": 0, "txack": 0, "uplinks": 0, "errors": 0}
        self._jobs: list[_Job] = []
        self._seq = itertools.count()
        self._cv = threading.Condition()
        self._stop = threading.Event()
        parsed = urlparse(mqtt_url)
        self.client = mqtt.Client(CallbackAPIVersion.VERSION2, client_id=f"vlp-virtual-ns-{uuid.uuid4().hex[:8]}")
        if parsed.username:
            self.client.username_pw_set(unquote(parsed.username), unquote(parsed.password or ""))
        if parsed.scheme == "mqtts":
            self.client.tls_set()
        self.client.reconnect_delay_set(0.1, 0.5)
        self.client.on_connect = self._on_connect
        self.client.on_message = self._on_message
        self._address = (parsed.hostname or "127.0.0.1", parsed.port or (8883 if parsed.scheme == "mqtts" else 1883))
        self._lock = threading.Lock()

    # --- lifecycle

    def start(self) -> VirtualNetworkServer:
        self.client.connect_async(*self._address, keepalive=30)
        self.client.loop_start()
        threading.Thread(target=self._run_jobs, name="virtual-ns-jobs", daemon=True).start()
        for dev_eui, application_id in self.applications.items():
            self._node(dev_eui)
            self._later(3.0, lambda d=dev_eui, a=application_id: self.publish_join(a, d))
        if self.settings.alive_interval_s > 0:
            self._later(self.settings.alive_interval_s, self._alive_round)
        return self

    def stop(self) -> None:
        self._stop.set()
        with self._cv:
            self._cv.notify_all()
        self.client.disconnect()
        self.client.loop_stop()

    def _on_connect(self, client, userdata, flags, reason_code, properties):
        if not reason_code.is_failure:
            client.subscribe([("application/+/device/+/command/down", 1), (DEVICE_FILTER, 1)])
            logger.info("virtual network server connected to %s:%s", *self._address)

    # --- the job queue (txack and uplinks happen later than the downlink)

    def _later(self, delay_s: float, action: Callable[[], None]) -> None:
        with self._cv:
            heapq.heappush(self._jobs, _Job(time.monotonic() + max(delay_s, 0.0), next(self._seq), action))
            self._cv.notify()

    def _run_jobs(self) -> None:
        while not self._stop.is_set():
            with self._cv:
                while not self._jobs and not self._stop.is_set():
                    self._cv.wait(0.5)
                if self._stop.is_set():
                    return
                wait = self._jobs[0].at - time.monotonic()
                if wait > 0:
                    self._cv.wait(wait)
                    continue
                job = heapq.heappop(self._jobs)
            try:
                job.action()
            except Exception:
                logger.exception("virtual network server job failed")

    # --- downlinks

    def _on_message(self, client, userdata, message):
        device = _DEVICE_TOPIC.match(message.topic)
        if device is not None:
            self.handle_device(device.group(1), bytes(message.payload))
            return
        match = DOWNLINK_TOPIC.match(message.topic)
        if match is None:
            return
        self.handle_downlink(match.group(1), match.group(2).lower(), bytes(message.payload))

    def handle_device(self, dev_eui: str, payload: bytes) -> str:
        """A registry message: the device was created (JSON with its application) or deleted (empty)."""
        if not payload:
            with self._lock:
                self.deleted.add(dev_eui)
                self.applications.pop(dev_eui, None)
                self.nodes.pop(dev_eui, None)
            logger.info("device %s deleted", dev_eui)
            return "deleted"
        try:
            application_id = str(json.loads(payload)["application_id"])
        except (ValueError, KeyError, TypeError):
            logger.warning("ignored a malformed registry message for %s", dev_eui)
            return "malformed"
        with self._lock:
            self.deleted.discard(dev_eui)
            self.applications[dev_eui] = application_id
        return "created"

    def handle_downlink(self, application_id: str, dev_eui: str, payload: bytes) -> str:
        """What ChirpStack does with a ``command/down`` message; returns what happened (for tests)."""
        try:
            body = json.loads(payload)
            item_id = str(uuid.UUID(body["id"]))
            fport = int(body["fPort"])
            data = base64.b64decode(body.get("data", ""), validate=True)
        except (ValueError, KeyError, TypeError, binascii.Error) as exc:
            logger.warning("ignored a malformed downlink for %s: %s", dev_eui, exc)
            self.counts["errors"] += 1
            return "malformed"
        if str(body.get("devEui", dev_eui)).lower() != dev_eui:
            logger.warning("ignored a downlink whose devEui differs from its topic (%s)", dev_eui)
            return "malformed"
        with self._lock:
            if dev_eui in self.deleted:  # as ChirpStack refuses to queue for a device it does not have
                self.counts["errors"] += 1
                logger.warning("ignored a downlink for the deleted device %s", dev_eui)
                return "unknown_device"
            if item_id in self.seen_ids:
                return "duplicate"  # ChirpStack keeps one queue item per id
            self.seen_ids.add(item_id)
            self.applications[dev_eui] = application_id
            self.counts["downlinks"] += 1
        if len(data) > self.rate.max_payload_bytes:
            self.publish_log(
                application_id,
                dev_eui,
                integration.LogCode.DOWNLINK_PAYLOAD_SIZE,
                "Device queue-item discarded because it exceeds the max. payload size",
                {
                    "max_payload_size": str(self.rate.max_payload_bytes),
                    "item_size": str(len(data)),
                    "queue_item_id": item_id,
                },
            )
            return "too_large"
        return self._try_send(application_id, dev_eui, item_id, fport, data, _expiry(body.get("expiresAt")))

    def _try_send(
        self, application_id: str, dev_eui: str, item_id: str, fport: int, data: bytes, expires_at: float | None
    ) -> str:
        """Send the queue item now or when the gateway's duty cycle allows, as ChirpStack does:
        a refusal is logged (``DOWNLINK_GATEWAY``) and the item kept, until it expires."""
        if expires_at is not None and time.time() >= expires_at:
            self.publish_log(
                application_id,
                dev_eui,
                integration.LogCode.EXPIRED,
                "Device queue-item discarded because it has expired",
                {"queue_item_id": item_id},
            )
            return "expired"
        scale = self.settings.airtime_scale
        duration = self.rate.downlink_airtime_ms(len(data)) / 1000 * scale
        now = time.monotonic()
        with self._lock:
            gateway = self.gateways.setdefault(application_id, Gateway())
            if (
                self.settings.enforce_duty_cycle
                and scale > 0
                and now < gateway.next_allowed - (duration / self.duty * self.settings.duty_tolerance)
            ):
                retry_in = gateway.next_allowed - now
            else:
                retry_in = None
                start = max(now, gateway.free_at)
                gateway.free_at = start + duration
                gateway.next_allowed = start + duration / self.duty
        if retry_in is not None:
            self.publish_log(application_id, dev_eui, integration.LogCode.DOWNLINK_GATEWAY, "DUTY_CYCLE_OVERFLOW", {})
            self._later(retry_in, lambda: self._try_send(application_id, dev_eui, item_id, fport, data, expires_at))
            return "duty_cycle"
        done_in = gateway.free_at - now

        def transmitted():
            self.publish_txack(application_id, dev_eui, item_id, len(data))
            for up_port, up_data in self._node(dev_eui).on_downlink(fport, data):
                self._later(
                    self.settings.report_delay_s,
                    lambda p=up_port, d=up_data: self.publish_uplink(application_id, dev_eui, p, d),
                )

        self._later(done_in, transmitted)
        return "scheduled"

    def _node(self, dev_eui: str) -> VirtualNode:
        with self._lock:
            return self.nodes.setdefault(dev_eui, VirtualNode(dev_eui))

    # --- events, as ChirpStack's MQTT integration publishes them

    def _device_info(self, application_id: str, dev_eui: str) -> integration.DeviceInfo:
        return integration.DeviceInfo(
            tenant_id="52f14cd4-c6f1-4fbd-8f87-4025e1d49242",
            tenant_name="Virtual lab",
            application_id=application_id,
            application_name=f"Virtual {application_id}",
            device_profile_name="VLP node (class C)",
            device_name=f"node-{dev_eui[-4:]}",
            dev_eui=dev_eui,
            device_class_enabled=common.DeviceClass.CLASS_C,
        )

    def _publish(self, application_id: str, dev_eui: str, kind: str, message) -> None:
        message.time.GetCurrentTime()
        topic = f"application/{application_id}/device/{dev_eui}/event/{kind}"
        self.client.publish(topic, json_format.MessageToJson(message, indent=None), qos=1)

    def publish_txack(self, application_id: str, dev_eui: str, item_id: str, size: int) -> None:
        with self._lock:
            self.counts["txack"] += 1
        self._publish(
            application_id,
            dev_eui,
            "txack",
            integration.TxAckEvent(
                downlink_id=next(self._seq) & 0xFFFFFFFF,
                device_info=self._device_info(application_id, dev_eui),
                queue_item_id=item_id,
                f_cnt_down=self.counts["txack"],
                gateway_id=GATEWAY_ID,
                tx_info=gw.DownlinkTxInfo(
                    frequency=int(airtime.region(self.settings.region).rx2_frequency_mhz * 1_000_000), power=14
                ),
            ),
        )

    def publish_uplink(self, application_id: str, dev_eui: str, fport: int, data: bytes) -> None:
        with self._lock:
            self.fcnt[dev_eui] = self.fcnt.get(dev_eui, 0) + 1
            fcnt = self.fcnt[dev_eui]
            self.counts["uplinks"] += 1
        self._publish(
            application_id,
            dev_eui,
            "up",
            integration.UplinkEvent(
                deduplication_id=str(uuid.uuid4()),
                device_info=self._device_info(application_id, dev_eui),
                dev_addr=dev_eui[-8:],
                dr=5,
                f_cnt=fcnt,
                f_port=fport,
                data=data,
                rx_info=[gw.UplinkRxInfo(gateway_id=GATEWAY_ID, rssi=-42, snr=9.5)],
            ),
        )

    def publish_join(self, application_id: str, dev_eui: str) -> None:
        self._publish(
            application_id,
            dev_eui,
            "join",
            integration.JoinEvent(
                deduplication_id=str(uuid.uuid4()),
                device_info=self._device_info(application_id, dev_eui),
                dev_addr=dev_eui[-8:],
            ),
        )

    def publish_log(self, application_id: str, dev_eui: str, code, description: str, context: dict) -> None:
        with self._lock:
            self.counts["errors"] += 1
        self._publish(
            application_id,
            dev_eui,
            "log",
            integration.LogEvent(
                device_info=self._device_info(application_id, dev_eui),
                level=integration.LogLevel.ERROR,
                code=code,
                description=description,
                context=context,
            ),
        )

    def _alive_round(self) -> None:
        interval = self.settings.alive_interval_s
        for dev_eui, application_id in list(self.applications.items()):
            self.publish_uplink(application_id, dev_eui, 1, self._node(dev_eui).alive(int(interval)))
        self._later(interval, self._alive_round)
