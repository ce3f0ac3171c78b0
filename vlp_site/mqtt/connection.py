"""One persistent paho-mqtt 2 connection per process.

``get_connection()`` starts it on first use (after a fork, a worker child gets its
own) and keeps it: paho's network thread reconnects with a backoff capped at
``MQTT_RECONNECT_MAX_S`` and resubscribes every filter on each connect. Publishing
is QoS 1 by default and waits for the broker's PUBACK, so "published" means the
broker has the message; when the broker is unreachable ``publish`` raises
``BrokerUnavailable`` at once instead of letting paho queue the message for later.

A persistent session (``clean_session=False``) keeps our subscriptions and the
messages for us in the broker while we are away, unless the broker loses it (a
restart without persistence, a crash, a fail-over): then whatever other clients
published between the broker's return and our resubscription went to no one.
``on_session(present, at)`` says, once the resubscription is acknowledged, whether
the broker still had the session (``at``: when it was acknowledged; from then on
nothing for us is dropped), so that its user can recover what may have been lost.
"""

from __future__ import annotations

import itertools
import logging
import os
import socket
import ssl
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any
from urllib.parse import unquote, urlparse

import paho.mqtt.client as mqtt
from django.conf import settings
from django.core.exceptions import ImproperlyConfigured
from paho.mqtt.enums import CallbackAPIVersion

from vlp_site.mqtt import topics

logger = logging.getLogger("vlp.mqtt")

CONNECTED = "connected"
DISCONNECTED = "disconnected"
#: The detail of a disconnection the client asked for (``stop()``).
STOPPED = "stopped"
CONNECTING = "connecting"


class BrokerUnavailable(Exception):
    """The broker did not take the message: not connected, or no PUBACK in time.

    ``handed_over``: paho has the message and may still deliver it (it re-sends an
    unacknowledged QoS 1 publish after reconnecting, and the broker may have had it
    and only its PUBACK was lost): the message's fate is unknown, not "not sent".
    """

    def __init__(self, message: str, *, handed_over: bool = False):
        super().__init__(message)
        self.handed_over = handed_over


@dataclass(frozen=True)
class BrokerAddress:
    host: str
    port: int
    username: str | None = None
    password: str | None = None
    tls: bool = False

    @property
    def display(self) -> str:
        """The address as people may see it: never with the password."""
        scheme = "mqtts" if self.tls else "mqtt"
        user = f"{self.username}@" if self.username else ""
        return f"{scheme}://{user}{self.host}:{self.port}"


def parse_mqtt_url(url: str) -> BrokerAddress:
    """``mqtt://[user[:password]@]host[:port]`` or ``mqtts://…`` (TLS, port 8883 by default)."""
    parsed = urlparse(url)
    if parsed.scheme not in ("mqtt", "mqtts") or not parsed.hostname:
        raise ImproperlyConfigured(f"MQTT_URL must look like mqtt://host:1883 or mqtts://host:8883, not {url!r}")
    tls = parsed.scheme == "mqtts"
    return BrokerAddress(
        host=parsed.hostname,
        port=parsed.port or (8883 if tls else 1883),
        username=unquote(parsed.username) if parsed.username else None,
        password=unquote(parsed.password) if parsed.password else None,
        tls=tls,
    )


@dataclass(frozen=True)
class Message:
    """A message as it arrived, detached from paho's objects."""

    topic: str
    payload: bytes
    qos: int
    retain: bool
    received_at: float


MessageCallback = Callable[[Message], None]
StateCallback = Callable[[str, float, str], None]  # state, since (epoch s), detail
SessionCallback = Callable[[bool, float], None]  # session present, subscribed since (epoch s)


class BrokerConnection:
    """A paho-mqtt client with its network loop in a background thread.

    ``subscribe(filter, callback)`` may be called before or after the connection is
    up and by several users of the same filter; callbacks run in paho's thread and
    must be quick (hand the message to a queue). ``on_state`` hears every change of
    the connection state.
    """

    _ids = itertools.count(1)

    def __init__(
        self,
        address: BrokerAddress,
        *,
        client_id: str = "",
        clean_session: bool = True,
        on_state: StateCallback | None = None,
        on_session: SessionCallback | None = None,
        keepalive: int = 30,
        reconnect_max_s: float = 4.0,
        publish_timeout_s: float = 5.0,
    ):
        self.address = address
        self.client_id = client_id or f"vlp-{socket.gethostname()}-{os.getpid()}-{next(self._ids)}"
        self.publish_timeout_s = publish_timeout_s
        self._on_state = on_state
        self._on_session = on_session
        self._clean_session = clean_session
        self._resubscription: tuple[int, bool] | None = None  # (mid, session present) awaiting its SUBACK
        self._lock = threading.Lock()
        self._subscriptions: dict[int, tuple[str, int, MessageCallback]] = {}
        self._handles = itertools.count(1)
        self._connected = threading.Event()
        self.state = CONNECTING
        self.since = time.time()
        self.detail = ""
        self._started = False
        client = mqtt.Client(
            CallbackAPIVersion.VERSION2,
            client_id=self.client_id,
            clean_session=clean_session,
            protocol=mqtt.MQTTv311,
        )
        if address.username:
            client.username_pw_set(address.username, address.password)
        if address.tls:
            client.tls_set(cert_reqs=ssl.CERT_REQUIRED)
        client.reconnect_delay_set(min_delay=min(0.25, reconnect_max_s), max_delay=reconnect_max_s)
        client.on_connect = self._handle_connect
        client.on_disconnect = self._handle_disconnect
        client.on_message = self._handle_message
        client.on_connect_fail = self._handle_connect_fail
        client.on_subscribe = self._handle_subscribe
        self._keepalive = keepalive
        self.client = client

    # --- lifecycle

    def start(self) -> BrokerConnection:
        if not self._started:
            self._started = True
            self.client.connect_async(self.address.host, self.address.port, keepalive=self._keepalive)
            self.client.loop_start()
        return self

    def stop(self) -> None:
        if self._started:
            self._started = False
            self.client.disconnect()
            self.client.loop_stop()
            self._set_state(DISCONNECTED, STOPPED)

    @property
    def connected(self) -> bool:
        return self._connected.is_set() and self.client.is_connected()

    def wait_connected(self, timeout: float) -> bool:
        return self._connected.wait(timeout)

    # --- publishing

    def publish(
        self, topic: str, payload: bytes | str, *, qos: int = 1, retain: bool = False, timeout: float | None = None
    ) -> None:
        """Publish and, for QoS 1 and 2, wait until the broker acknowledges it."""
        if not self.connected:
            raise BrokerUnavailable(f"not connected to the MQTT broker at {self.address.display}")
        info = self.client.publish(topic, payload, qos=qos, retain=retain)
        # paho keeps a QoS 1/2 message it could not send (no connection) and sends it on reconnect.
        kept = qos > 0 and info.rc != mqtt.MQTT_ERR_QUEUE_SIZE
        if info.rc != mqtt.MQTT_ERR_SUCCESS:
            raise BrokerUnavailable(
                f"the MQTT broker did not take the message: {mqtt.error_string(info.rc)}", handed_over=kept
            )
        if qos == 0:
            return
        try:
            info.wait_for_publish(self.publish_timeout_s if timeout is None else timeout)
        except (RuntimeError, ValueError) as exc:
            raise BrokerUnavailable(f"the MQTT broker did not take the message: {exc}", handed_over=kept) from None
        if not info.is_published():
            raise BrokerUnavailable(
                f"no acknowledgement from the MQTT broker at {self.address.display} in time", handed_over=True
            )

    # --- subscribing

    def subscribe(self, topic_filter: str, callback: MessageCallback, *, qos: int = 1) -> int:
        """Deliver messages matching ``topic_filter`` to ``callback``; returns a handle for ``unsubscribe``.

        An invalid filter raises ``topics.TopicError`` here, before it is kept: kept, it
        would be sent again on every reconnect, where paho raises in its network thread.
        """
        topics.check_subscription(topic_filter)
        with self._lock:
            handle = next(self._handles)
            first = all(existing != topic_filter for existing, _, _ in self._subscriptions.values())
            self._subscriptions[handle] = (topic_filter, qos, callback)
        if first and self.client.is_connected():
            self.client.subscribe(topic_filter, qos=qos)
        return handle

    def unsubscribe(self, handle: int) -> None:
        with self._lock:
            entry = self._subscriptions.pop(handle, None)
            last = entry is not None and all(f != entry[0] for f, _, _ in self._subscriptions.values())
        if last and self.client.is_connected():
            self.client.unsubscribe(entry[0])

    def filters(self) -> set[str]:
        with self._lock:
            return {topic_filter for topic_filter, _, _ in self._subscriptions.values()}

    # --- paho callbacks (network thread)

    def _handle_connect(self, client, userdata, flags, reason_code, properties) -> None:
        if reason_code.is_failure:
            self._set_state(DISCONNECTED, f"refused by the broker: {reason_code}")
            return
        present = bool(getattr(flags, "session_present", False))
        with self._lock:
            wanted = {topic_filter: qos for topic_filter, qos, _ in self._subscriptions.values()}
            self._resubscription = None
            if wanted:
                rc, mid = client.subscribe(list(wanted.items()))
                if rc == mqtt.MQTT_ERR_SUCCESS:
                    self._resubscription = (mid, present)
        self._connected.set()
        self._set_state(CONNECTED, "")
        if not wanted:
            self._report_session(present)

    def _handle_subscribe(self, client, userdata, mid, reason_codes, properties) -> None:
        with self._lock:
            pending, self._resubscription = self._resubscription, None
            if pending is not None and pending[0] != mid:
                self._resubscription, pending = pending, None
        if pending is not None:
            self._report_session(pending[1])

    def _report_session(self, present: bool) -> None:
        if not present and not self._clean_session:  # a clean session never has one
            logger.warning(
                "MQTT %s: the broker had no session for us; messages for us may have been lost", self.client_id
            )
        if self._on_session:
            try:
                self._on_session(present, time.time())
            except Exception:
                logger.exception("MQTT session callback failed")

    def _handle_disconnect(self, client, userdata, flags, reason_code, properties) -> None:
        self._connected.clear()
        if not self._started:  # stop() asked for it: not a lost broker
            self._set_state(DISCONNECTED, STOPPED)
            return
        self._set_state(DISCONNECTED, "" if not reason_code.is_failure else str(reason_code))

    def _handle_connect_fail(self, client, userdata) -> None:
        self._connected.clear()
        self._set_state(DISCONNECTED, f"cannot reach {self.address.display}")

    def _handle_message(self, client, userdata, message) -> None:
        received = Message(message.topic, bytes(message.payload), message.qos, bool(message.retain), time.time())
        with self._lock:
            targets = [cb for f, _, cb in self._subscriptions.values() if mqtt.topic_matches_sub(f, message.topic)]
        for callback in targets:
            try:
                callback(received)
            except Exception:  # one consumer's bug must not stop the network thread
                logger.exception("MQTT message callback failed for %s", message.topic)

    def _set_state(self, state: str, detail: str) -> None:
        if state == self.state and detail == self.detail:
            return
        changed = state != self.state
        self.state, self.detail = state, detail
        if changed:
            self.since = time.time()
            logger.log(
                logging.INFO if state == CONNECTED or detail == STOPPED else logging.WARNING,
                "MQTT %s %s %s",
                self.client_id,
                state,
                detail or self.address.display,
            )
        if self._on_state and changed:
            try:
                self._on_state(state, self.since, detail)
            except Exception:
                logger.exception("MQTT state callback failed")

    def describe(self) -> dict[str, Any]:
        return {"state": self.state, "since": self.since, "detail": self.detail}


def connection_from_settings(**kwargs) -> BrokerConnection:
    """A new (not yet started) connection to ``MQTT_URL`` with the configured timings."""
    kwargs.setdefault("keepalive", settings.MQTT_KEEPALIVE_S)
    kwargs.setdefault("reconnect_max_s", settings.MQTT_RECONNECT_MAX_S)
    kwargs.setdefault("publish_timeout_s", settings.MQTT_PUBLISH_TIMEOUT_S)
    return BrokerConnection(parse_mqtt_url(settings.MQTT_URL), **kwargs)


_process_connection: tuple[int, BrokerConnection] | None = None
_process_lock = threading.Lock()


def get_connection(wait_s: float = 2.0) -> BrokerConnection:
    """This process's connection, started on first use; waits up to ``wait_s`` for the first connect."""
    global _process_connection
    with _process_lock:
        if _process_connection is None or _process_connection[0] != os.getpid():
            connection = connection_from_settings().start()
            _process_connection = (os.getpid(), connection)
            fresh = True
        else:
            connection = _process_connection[1]
            fresh = False
    if fresh and wait_s:
        connection.wait_connected(wait_s)
    return connection


def reset_connection() -> None:
    """Stop and forget this process's connection (tests, and settings changes)."""
    global _process_connection
    with _process_lock:
        if _process_connection is not None and _process_connection[0] == os.getpid():
            _process_connection[1].stop()
        _process_connection = None
