"""What the listener does with events about configurations (registered in ``nodes.uplinks``).

fPort 1 (alive) and fPort 2 (configuration report) payloads are wire protocol v1,
whose codec lives here; ``txack``, ``ack`` and ``log`` events move node
configurations; the periodic sweep fails what timed out and re-enqueues what a dead
worker left behind.
"""

from __future__ import annotations

import logging

from configs import codec, delivery, tasks
from nodes import uplinks
from nodes.models import Node
from nodes.network_servers import Event, EventKind
from vlp_site.trace.choices import Level
from vlp_site.trace.services import emit

logger = logging.getLogger("vlp.listener")

GATEWAY_REASONS = {
    "TOO_LATE": "it reached the gateway too late to be sent",
    "TOO_EARLY": "it reached the gateway too early",
    "COLLISION_PACKET": "another downlink was scheduled at the same time",
    "COLLISION_BEACON": "it collided with a class B beacon",
    "TX_FREQ": "the gateway cannot send on that frequency",
    "TX_POWER": "the gateway cannot send at that power",
    "GPS_UNLOCKED": "the gateway's GPS is not locked",
    "QUEUE_FULL": "the gateway's queue is full",
    "INTERNAL_ERROR": "the gateway had an internal error",
    "DUTY_CYCLE_OVERFLOW": "the gateway's duty-cycle budget is used up",
    "IGNORED": "the gateway ignored it",
}
# Log codes that mean a downlink will not be delivered.
DOWNLINK_CODES = {"DOWNLINK_PAYLOAD_SIZE", "EXPIRED", "F_CNT_DOWN", "DOWNLINK_CODEC"}
# The gateway did not send it this time; ChirpStack keeps the queue item and tries again
# (until it expires: the downlink's expiresAt is the platform's send timeout).
GATEWAY_RETRY_CODE = "DOWNLINK_GATEWAY"


def log_reason(event: Event) -> str:
    """A ChirpStack (or The Things Stack) downlink error as a person reads it."""
    context = event.context
    if event.code == "DOWNLINK_PAYLOAD_SIZE":
        size, limit = context.get("item_size"), context.get("max_payload_size")
        if size and limit:
            return f"the network server discarded it: its {size}-byte payload exceeds the {limit}-byte maximum"
        return "the network server discarded it: the payload exceeds the maximum size"
    if event.code == "DOWNLINK_GATEWAY":
        status = (event.description or "").strip().upper()
        return f"the gateway did not send it: {GATEWAY_REASONS.get(status, status.lower() or 'unknown error')}"
    if event.code == "EXPIRED":
        return "expired: the network server dropped it, unsent, at the send timeout"
    if event.code == "F_CNT_DOWN":
        return "the network server discarded it: its frame counter is invalid"
    description = event.description or "no description"
    return f"the network server reported {event.code or 'an error'}: {description}"


@uplinks.register(EventKind.UP, fport=codec.ALIVE_FPORT)
def alive(node: Node, event: Event) -> str:
    health = codec.decode_alive(event.data)
    return uplinks.record_alive(
        node, at=uplinks.event_time(event), battery_mv=health.battery_mv, temperature_c=health.temperature_c
    )


@uplinks.register(EventKind.UP, fport=codec.REPORT_FPORT)
def report(node: Node, event: Event) -> str:
    result = codec.decode_report(event.data)
    uplinks.record_seen(node, at=uplinks.event_time(event))
    return delivery.apply_report(node, result, event_id=event.event_id)


@uplinks.register(EventKind.TXACK)
def txack(node: Node, event: Event) -> str:
    return delivery.mark_sent(node, event.downlink_id)


@uplinks.register(EventKind.QUEUED)
def queued(node: Node, event: Event) -> str:
    return delivery.mark_queued_by_network_server(node, event.downlink_id)


@uplinks.register(EventKind.ACK)
def ack(node: Node, event: Event) -> str:
    # An ack that names no downlink cannot be told from a forged or garbled one: it
    # must not move (least of all fail) whichever row happens to be pending.
    if event.downlink_id is None:
        return "unknown_downlink"
    if event.acknowledged:
        return delivery.mark_sent(node, event.downlink_id)
    return delivery.fail_downlink(node, event.downlink_id, "the node did not acknowledge the downlink")


@uplinks.register(EventKind.LOG)
def log(node: Node, event: Event) -> str:
    if event.code == GATEWAY_RETRY_CODE:
        emit(
            node.testbed,
            "network_server.gateway_retry",
            f"The gateway did not send a downlink to {node.name} ({node.dev_eui}): "
            f"{log_reason(event).removeprefix('the gateway did not send it: ')}; the network server will try again.",
            level=Level.WARNING,
            data={"dev_eui": node.dev_eui, "code": event.code, "context": dict(event.context)},
        )
        return "handled"
    if event.code in DOWNLINK_CODES or (event.level == "ERROR" and event.downlink_id is not None):
        outcome = delivery.fail_downlink(
            node, event.downlink_id, log_reason(event), detail={"code": event.code, "context": dict(event.context)}
        )
        if outcome != "unknown_downlink":
            return outcome
    level = {"ERROR": Level.ERROR, "WARNING": Level.WARNING}.get(event.level, Level.INFO)
    emit(
        node.testbed,
        "network_server.log",
        f"Network server about {node.name} ({node.dev_eui}): {event.code} {event.description}".strip(),
        level=level,
        data={"dev_eui": node.dev_eui, "code": event.code, "context": dict(event.context)},
    )
    return "handled"


def sweep() -> None:
    """Fail what timed out, and give lost queued rows new slots and tasks."""
    delivery.expire_overdue()
    lost = delivery.reschedule_lost()
    if lost:
        tasks.enqueue(lost)


uplinks.register_periodic(sweep)


def recover_lost_session(before) -> None:
    """The broker lost the listener's session: publish again what may have lost its outcome."""
    again = delivery.recover_lost_outcomes(before)
    if again:
        tasks.enqueue(again)


uplinks.register_session_lost(recover_lost_session)
