"""Turning the network server's events into state: the services ``mqtt_listen`` calls.

``handle_message(topic, payload)`` parses one MQTT message with the deployment's
adapter, finds the node, and hands the event to the handler registered for its kind
(and fPort). ``nodes`` handles what concerns the node itself (joins, liveness);
apps that nodes must not import register their own handlers at start-up
(``configs`` registers fPort 1 and 2, ``txack``, ``ack`` and ``log``) and the
periodic jobs the listener runs between messages. A malformed message — bad JSON,
bad base64, an unknown device, a payload of the wrong length — is logged and traced
as a warning and never raises.
"""

from __future__ import annotations

import datetime as dt
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass

from django.db import transaction
from django.db.models import Q
from django.utils import timezone

from nodes.models import Node, Testbed
from nodes.network_servers import Event, EventKind, MalformedEvent, NetworkServer, NetworkServerError
from nodes.network_servers import get_network_server as _default_network_server
from vlp_site.trace.choices import Level
from vlp_site.trace.services import emit

logger = logging.getLogger("vlp.listener")

Handler = Callable[[Node, Event], str | None]

_handlers: dict[tuple[EventKind, int | None], Handler] = {}
_session_lost: list[Callable[[dt.datetime], object]] = []
_periodic: list[Callable[[], object]] = []


def register(kind: EventKind, fport: int | None = None):
    """Decorator: ``handler(node, event)`` handles events of ``kind`` (uplinks: on ``fport``)."""

    def decorate(handler: Handler) -> Handler:
        _handlers[(kind, fport)] = handler
        return handler

    return decorate


def register_periodic(job: Callable[[], object]) -> Callable[[], object]:
    """Run ``job()`` on every tick of the listener (sweeps, timeouts)."""
    if job not in _periodic:
        _periodic.append(job)
    return job


def periodic_jobs() -> list[Callable[[], object]]:
    return list(_periodic)


def register_session_lost(job: Callable[[dt.datetime], object]) -> Callable[[dt.datetime], object]:
    """Run ``job(before)`` when the broker lost the listener's session: events published
    before ``before`` (when the listener was subscribed again) may never arrive."""
    if job not in _session_lost:
        _session_lost.append(job)
    return job


def session_lost_jobs() -> list[Callable[[dt.datetime], object]]:
    return list(_session_lost)


@dataclass(frozen=True)
class Outcome:
    """What became of one message: handled, duplicate, ignored, malformed, unknown_device, …"""

    status: str
    detail: str = ""


class WarningBudget:
    """At most ``per_window`` malformed-message warnings per testbed per window in the trace.

    Every message is still logged; a flood (a broken device, a fuzzer) costs the trace a
    summary line instead of thousands.
    """

    def __init__(self, per_window: int = 20, window_s: float = 60.0):
        self.per_window, self.window_s = per_window, window_s
        self._spent: dict[int, tuple[float, int, int]] = {}  # testbed → (window start, traced, suppressed)

    def allow(self, testbed: Testbed) -> bool:
        now = time.monotonic()
        start, traced, suppressed = self._spent.get(testbed.pk, (now, 0, 0))
        if now - start >= self.window_s:
            if suppressed:
                emit(
                    testbed,
                    "listener.malformed_suppressed",
                    f"{suppressed} more malformed message(s) in the last {self.window_s:g} s; see the listener's log.",
                    level=Level.WARNING,
                    data={"suppressed": suppressed},
                )
            start, traced, suppressed = now, 0, 0
        if traced < self.per_window:
            self._spent[testbed.pk] = (start, traced + 1, suppressed)
            return True
        self._spent[testbed.pk] = (start, traced, suppressed + 1)
        return False


_budget = WarningBudget()


def testbeds_of_application(network_server: NetworkServer, application_id: str) -> list[Testbed]:
    found = []
    for testbed in Testbed.objects.all():
        try:
            if network_server.application_id(testbed) == application_id:
                found.append(testbed)
        except NetworkServerError:
            continue
    return found


def warn(testbeds, kind: str, message: str, data: dict) -> None:
    logger.warning("%s", message)
    for testbed in testbeds:
        if _budget.allow(testbed):
            emit(testbed, kind, message, level=Level.WARNING, data=data)


def _in_service():
    # A retired node's device left the network server: whatever still arrives for it
    # is an unknown device's, and changes no state.
    return Node.objects.select_related("testbed").filter(retired_at__isnull=True)


class NodeCache:
    """The listener's nodes by DevEUI, all loaded in one query and reloaded every ``ttl_s`` seconds.

    A DevEUI that is not among them is looked up on its own (a node added since the
    last load) and, if unknown, remembered as unknown until the next load, so a flood
    from a stranger costs no query per message.
    """

    def __init__(self, ttl_s: float = 10.0):
        self.ttl_s = ttl_s
        self._nodes: dict[str, Node | None] = {}
        self._loaded_at = -float("inf")

    def get(self, dev_eui: str) -> Node | None:
        if time.monotonic() - self._loaded_at > self.ttl_s:
            self._nodes = {node.dev_eui: node for node in _in_service()}
            self._loaded_at = time.monotonic()
        if dev_eui not in self._nodes:
            self._nodes[dev_eui] = _in_service().filter(dev_eui=dev_eui).first()
        return self._nodes[dev_eui]

    def clear(self) -> None:
        self._loaded_at = -float("inf")


def handle_message(
    topic: str, payload: bytes, *, network_server: NetworkServer | None = None, nodes: NodeCache | None = None
) -> Outcome:
    """Apply one MQTT message from the network server; never raises for bad input."""
    ns = network_server or _default_network_server()
    try:
        event = ns.parse_event(topic, payload)
    except MalformedEvent as exc:
        node = _in_service().filter(dev_eui=exc.dev_eui).first() if exc.dev_eui else None
        testbeds = [node.testbed] if node else testbeds_of_application(ns, exc.application_id)
        warn(testbeds, "listener.malformed", f"Malformed message on {topic[:200]}: {exc}", {"topic": topic[:200]})
        return Outcome("malformed", str(exc))
    if event is None:
        return Outcome("ignored", "not an event topic")
    node = nodes.get(event.dev_eui) if nodes else _in_service().filter(dev_eui=event.dev_eui).first()
    if node is None or not _same_application(ns, node, event.application_id):
        warn(
            testbeds_of_application(ns, event.application_id),
            "listener.unknown_device",
            f"{event.kind} event from unknown device {event.dev_eui} in application {event.application_id}.",
            {"dev_eui": event.dev_eui, "application_id": event.application_id, "kind": str(event.kind)},
        )
        return Outcome("unknown_device", event.dev_eui)
    if event.simulated:
        warn(
            [node.testbed],
            "network_server.simulated_uplink",
            f"The network server's console simulated a fPort {event.fport} uplink of {node.name} "
            f"({node.dev_eui}), {bytes(event.data).hex()[:64]}: shown here, not taken as the node's word.",
            {"dev_eui": node.dev_eui, "fport": event.fport, "data_hex": bytes(event.data).hex()[:484]},
        )
        return Outcome("simulated", event.dev_eui)
    handler = _handlers.get((event.kind, event.fport)) or _handlers.get((event.kind, None))
    if handler is None:
        logger.debug("no handler for %s fPort %s from %s", event.kind, event.fport, node.dev_eui)
        return Outcome("ignored", f"no handler for {event.kind} on fPort {event.fport}")
    try:
        with transaction.atomic():
            return Outcome(handler(node, event) or "handled")
    except ValueError as exc:  # the codec's PayloadError: wrong length, unknown modulation, …
        warn(
            [node.testbed],
            "listener.malformed",
            f"{node.name} ({node.dev_eui}) sent an unreadable fPort {event.fport} payload "
            f"{bytes(event.data).hex()[:64]}: {exc}.",
            {"dev_eui": node.dev_eui, "fport": event.fport},
        )
        return Outcome("malformed", str(exc))


def _same_application(ns: NetworkServer, node: Node, application_id: str) -> bool:
    try:
        return ns.application_id(node.testbed) == application_id
    except NetworkServerError:
        return False


def event_time(event: Event) -> dt.datetime:
    """The network server's time of the event, or now; never later than now."""
    now = timezone.now()
    return min(event.time, now) if event.time else now


# --- what nodes handles itself


def record_alive(node: Node, *, at: dt.datetime, battery_mv: int, temperature_c: float) -> str:
    """A node's health from its fPort 1 uplink; an older or repeated uplink changes nothing."""
    updated = (
        Node.objects.filter(pk=node.pk)
        .filter(Q(last_seen_at__isnull=True) | Q(last_seen_at__lt=at))
        .update(last_seen_at=at, battery_mv=battery_mv, temperature_c=temperature_c)
    )
    if not updated:
        return "duplicate"
    # Debug level: a routine reading, for the pages that show it live (battery, last seen).
    emit(
        node.testbed,
        "node.alive",
        f"Node {node.name} ({node.dev_eui}) is alive: battery {battery_mv} mV, {temperature_c:g} °C.",
        level=Level.DEBUG,
        data={
            "dev_eui": node.dev_eui,
            "battery_mv": battery_mv,
            "temperature_c": temperature_c,
            "last_seen_at": at.isoformat(),
        },
    )
    return "handled"


def record_seen(node: Node, *, at: dt.datetime) -> str:
    updated = (
        Node.objects.filter(pk=node.pk)
        .filter(Q(last_seen_at__isnull=True) | Q(last_seen_at__lt=at))
        .update(last_seen_at=at)
    )
    return "handled" if updated else "duplicate"


@register(EventKind.JOIN)
def _joined(node: Node, event: Event) -> str:
    at = event_time(event)
    if record_seen(node, at=at) == "duplicate":
        return "duplicate"
    address = f" with DevAddr {event.dev_addr}" if event.dev_addr else ""
    emit(
        node.testbed,
        "node.joined",
        f"Node {node.name} ({node.dev_eui}) joined{address}.",
        data={
            "dev_eui": node.dev_eui,
            "dev_addr": event.dev_addr,
        },
    )
    return "handled"


@register(EventKind.STATUS)
def _status(node: Node, event: Event) -> str:
    return record_seen(node, at=event_time(event))


@register(EventKind.UP)
def _other_uplink(node: Node, event: Event) -> str:
    # An uplink on a port no app reads still tells us the node is alive.
    return record_seen(node, at=event_time(event))
