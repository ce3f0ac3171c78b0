"""The one interface every network-server adapter implements.

An adapter knows two things about its network server: its MQTT formats (the topic
and JSON of a downlink, and how to read the events it publishes) and its device
management API (create, delete, get a device). Everything else in the platform
talks to ``NetworkServer`` and the ``Event`` it produces, never to a format.
"""

from __future__ import annotations

import abc
import datetime as dt
import enum
import re
import uuid
from collections.abc import Mapping
from dataclasses import dataclass, field

_APP_KEY = re.compile(r"^[0-9a-f]{32}$")
_KEY_SEPARATORS = re.compile(r"[\s:\-_.]")


class EventKind(enum.StrEnum):
    UP = "up"
    JOIN = "join"
    ACK = "ack"
    TXACK = "txack"
    LOG = "log"
    STATUS = "status"
    QUEUED = "queued"  # the network server took the downlink into its queue (The Things Stack)


@dataclass(frozen=True)
class Event:
    """Something the network server reported about one device, in the platform's terms.

    ``downlink_id`` is our id of the downlink an ``ack``/``txack``/``log`` is about
    (ChirpStack's ``queueItemId``), when the network server says; ``event_id`` is
    the network server's id of the event (ChirpStack's ``deduplicationId``), used to
    recognise duplicates. ``time`` is the network server's time of the event.
    """

    kind: EventKind
    application_id: str
    dev_eui: str
    time: dt.datetime | None = None
    event_id: str = ""
    fport: int | None = None
    data: bytes = b""
    fcnt: int | None = None
    downlink_id: uuid.UUID | None = None
    acknowledged: bool | None = None
    level: str = ""
    code: str = ""
    description: str = ""
    context: Mapping[str, str] = field(default_factory=dict)
    dev_addr: str = ""
    # An uplink the network server's console made up (The Things Stack's "simulate uplink"):
    # shown in the trace, never taken as the node's word.
    simulated: bool = False


class MalformedEvent(ValueError):
    """A message on an event topic that is not a valid event; ``dev_eui``/``application_id`` when known."""

    def __init__(self, message: str, *, application_id: str = "", dev_eui: str = ""):
        super().__init__(message)
        self.application_id = application_id
        self.dev_eui = dev_eui


class NetworkServerError(Exception):
    """The network server refused a device operation; the message is for people."""


class DeviceRefused(NetworkServerError):
    """The network server answered, and said no (bad request, already exists, unauthorised…)."""


class NetworkServerUnavailable(NetworkServerError):
    """The network server could not be reached or did not answer in time."""


class NotConfigured(NetworkServerError):
    """The testbed lacks what the network server needs (e.g. its application id)."""


@dataclass(frozen=True)
class Device:
    """What we tell a network server about a device we create there."""

    application_id: str
    dev_eui: str
    name: str
    join_eui: str = ""
    description: str = ""


def normalize_app_key(value: str) -> str:
    """An AppKey as 32 lowercase hex digits; raises ``ValueError`` without echoing the key."""
    if not isinstance(value, str):
        raise ValueError("An AppKey is 32 hex digits (16 bytes).")
    compact = _KEY_SEPARATORS.sub("", value).lower()
    if compact.startswith("0x"):
        compact = compact[2:]
    if not _APP_KEY.match(compact):
        raise ValueError("An AppKey is 32 hex digits (16 bytes); separators and case do not matter.")
    return compact


class NetworkServer(abc.ABC):
    """A LoRaWAN network server as the platform uses it."""

    name: str = ""

    # --- the testbed's application

    def application_id(self, testbed) -> str:
        """The testbed's application in this network server; raises ``NotConfigured`` when unset."""
        if not testbed.application_id:
            raise NotConfigured(
                f"testbed {testbed.slug} has no network-server application id; set it in the testbed's settings"
            )
        return testbed.application_id

    # --- MQTT formats

    @abc.abstractmethod
    def downlink(
        self,
        application_id: str,
        dev_eui: str,
        downlink_id: uuid.UUID,
        fport: int,
        payload: bytes,
        *,
        expires_at: dt.datetime | None = None,
    ):
        """The ``(topic, message bytes)`` that queue ``payload`` for the device.

        ``expires_at``: when the network server should drop the downlink if it has not
        sent it by then (where the server supports an expiry), so a downlink the
        platform has given up on is not sent later behind its back."""

    @abc.abstractmethod
    def event_filters(self, application_id: str) -> list[str]:
        """Topic filters under which the network server publishes the application's events."""

    @abc.abstractmethod
    def console_prefix(self, application_id: str) -> str:
        """The topic prefix of the application, for the MQTT test console."""

    @abc.abstractmethod
    def is_command_topic(self, topic: str) -> bool:
        """Whether ``topic`` is one the network server takes commands on (queue a downlink…),
        as opposed to the events it publishes: the only topics the console may publish to."""

    @abc.abstractmethod
    def parse_event(self, topic: str, payload: bytes) -> Event | None:
        """The event a message carries; None for topics that are not events we read.

        Raises ``MalformedEvent`` for anything that is not a valid event.
        """

    # --- device management

    @abc.abstractmethod
    def create_device(self, device: Device, app_key: str) -> None:
        """Create the device with its LoRaWAN 1.0.x AppKey; all or nothing."""

    @abc.abstractmethod
    def delete_device(self, application_id: str, dev_eui: str) -> bool:
        """Delete the device; False when it did not exist (not an error)."""

    @abc.abstractmethod
    def get_device(self, application_id: str, dev_eui: str) -> dict | None:
        """What the network server knows of the device, or None when it does not exist."""
