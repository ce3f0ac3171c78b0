"""The journey of a node configuration after it is planned.

    queued ──publish──► published ──txack──► sent ──fPort 2 report──► applied
       │  ▲                 │                  │                      (or failed: the node's reason)
       │  └─broker refused──┘                  └─no report in time──► failed "no report from node"
       └─cancelled / refused before sending / last attempt failed ──► failed, with the reason

Every change is one conditional UPDATE (``filter(pk=…, state=…).update(…)``): of
two workers or listeners handling the same row or event, one changes it and the
other changes nothing, so duplicates and redeliveries are harmless. Every change
that happened emits a trace event. The Celery task (``configs.tasks.deliver``) and
the listener (``configs.uplinks``) call these functions and nothing else.

A publish is claimed before it is sent: the row becomes published and its trace
event is saved, atomically (one statement on PostgreSQL); the event's push to the
live trace is started before the downlink goes to the broker, and the two travel
side by side (the task waits for both). The network server's sent can only follow the
downlink's round trip through the broker, the network server and the listener, so
the browser sees published first. If the broker does not take the message, the row
goes back to queued with the error as its reason and its next attempt reserved in
the gateway's schedule, until the attempts run out. If the broker may still have it (paho
took it and re-sends it after reconnecting; or only the PUBACK was lost), the next attempt
goes under a fresh downlink id: the network server answers one id once, and the answer to
the first may be lost (below).

A broker that loses the listener's session (a restart without persistence, a crash,
a fail-over) drops every event published between its return and the listener's
resubscription: the network server re-sends what it had in flight or queued as soon as
it is back, often before the listener. The downlinks those events were about went
out, but their rows would wait for a txack or a report that never comes, and fail.
So when the listener finds its session gone, every row published or sent before its
resubscription that is still waiting a grace period later is published again
(``recover_lost_outcomes``) under a fresh downlink id — the network server keeps one
queue item per id and may never answer the old one again — in a new slot; a late
event of the old id then matches nothing. A row whose node has a later configuration
fails instead: published again it would come after, and undo, the later one.
"""

from __future__ import annotations

import datetime as dt
import logging
import uuid
from collections.abc import Iterable
from dataclasses import dataclass

from django.conf import settings
from django.db import IntegrityError, transaction
from django.db import connection as database
from django.db.models import Max, Q
from django.utils import timezone

from configs import codec, pacing
from configs.choices import PENDING_STATES, State
from configs.models import Configuration, NodeConfiguration
from nodes.models import Node, Testbed
from nodes.network_servers import NetworkServerError, get_network_server
from vlp_site.mqtt import BrokerUnavailable, get_connection
from vlp_site.trace.choices import Level
from vlp_site.trace.push import overlapped
from vlp_site.trace.services import Event, emit, emit_if_changed, sql_name

logger = logging.getLogger("vlp.delivery")

# A task may fire this much before its slot (clock granularity) and still publish.
EARLY_TOLERANCE = dt.timedelta(milliseconds=20)

NODE_REASONS = {
    codec.ReportResult.BAD_LENGTH: "the node refused the payload: bad length",
    codec.ReportResult.UNKNOWN_MODULATION: "the node refused the payload: unknown modulation",
    codec.ReportResult.OUT_OF_RANGE: "the node refused the payload: a parameter is out of range",
}
# What the sweeps write when they stop waiting. Such a row may still reach its node
# (ChirpStack keeps trying); the node's own report then wins over the timeout.
NOT_SENT_REASON = "no transmission acknowledgement from the network server"
NO_REPORT_REASON = "no report from node"
TIMED_OUT_REASONS = (NOT_SENT_REASON, NO_REPORT_REASON)
# How many of a node's newest timed-out rows a late report is matched against.
LATE_REPORT_CANDIDATES = 20


@dataclass(frozen=True)
class Attempt:
    """What a delivery task did: ``outcome`` is published, skipped, not_due, retry or failed."""

    outcome: str
    retry_at: dt.datetime | None = None
    detail: str = ""


def _load(pk: int) -> NodeConfiguration | None:
    """The row with what its downlink needs (its node and testbed), in one query."""
    return NodeConfiguration.objects.select_related("node__testbed").filter(pk=pk).first()


def _data(row: NodeConfiguration, state: str, **extra) -> dict:
    return {
        "configuration": row.configuration_id,
        "node_configuration": row.pk,
        "dev_eui": row.node.dev_eui,
        "downlink_id": str(row.downlink_id),
        "state": state,
        **extra,
    }


def _who(row: NodeConfiguration) -> str:
    return f"{row.node.name} ({row.node.dev_eui})"


def _local(moment: dt.datetime) -> str:
    return timezone.localtime(moment).strftime("%H:%M:%S")


# --- publishing (the Celery task)


def publish(pk: int, *, connection=None, network_server=None) -> Attempt:
    """Hand a queued node configuration's downlink to the broker, once, at its slot."""
    row = _load(pk)
    if row is None or row.state != State.QUEUED:
        return Attempt("skipped", detail="not queued")
    now = timezone.now()
    if row.expected_send_at is not None and row.expected_send_at - EARLY_TOLERANCE > now:
        return Attempt("not_due", retry_at=row.expected_send_at)
    testbed = row.node.testbed
    ns = network_server or get_network_server()
    payload = bytes(row.payload)
    try:
        pacing.check_payload_size(testbed, len(payload))
        topic, message = ns.downlink(
            ns.application_id(testbed),
            row.node.dev_eui,
            row.downlink_id,
            testbed.downlink_fport,
            payload,
            # The network server drops it when the platform would call it failed.
            expires_at=now + dt.timedelta(seconds=settings.DELIVERY_SEND_TIMEOUT_S),
        )
    except (pacing.PayloadTooLarge, NetworkServerError, ValueError) as exc:
        return Attempt("failed") if _fail(row, str(exc), from_states=(State.QUEUED,)) else Attempt("skipped")

    # The claim's trace push is started before the downlink goes to the broker and
    # travels beside it; the block waits for both.
    with overlapped():
        if not _claim(row, now):
            return Attempt("skipped", detail="claimed elsewhere")
        try:
            (connection or get_connection()).publish(topic, message, qos=1)
        except BrokerUnavailable as exc:
            refused, handed_over = str(exc), exc.handed_over
        else:
            return Attempt("published")
    # Outside the block: the published event is out before the retry or failure event.
    return _publish_failed(row, now, refused, fresh_id=handed_over)


def _claim_sql() -> str:
    """The claim in SQL, as the ORM would write ``filter(pk=…, state=queued,
    expected_send_at=…).update(…)``: it goes with its trace event in one statement
    (``emit_if_changed``). The names come from the model's ``_meta``."""
    meta = NodeConfiguration._meta

    def column(name: str) -> str:
        return sql_name(meta.get_field(name).column)

    return (
        f"UPDATE {sql_name(meta.db_table)} SET {column('state')} = %s, {column('published_at')} = %s, "
        f"{column('reason')} = '' WHERE {sql_name(meta.pk.column)} = %s AND {column('state')} = %s "
        f"AND {column('expected_send_at')} {{slot}} RETURNING {sql_name(meta.pk.column)}"
    )


_CLAIM_SQL = _claim_sql()


def _claim(row: NodeConfiguration, now: dt.datetime) -> bool:
    """Mark a queued row published, with its trace event, unless another run did first."""
    meta = NodeConfiguration._meta

    def prepared(name: str, value):
        return meta.get_field(name).get_db_prep_value(value, database)

    params = [State.PUBLISHED.value, prepared("published_at", now), row.pk, State.QUEUED.value]
    if row.expected_send_at is None:
        change = _CLAIM_SQL.format(slot="IS NULL")
    else:
        change = _CLAIM_SQL.format(slot="= %s")
        params.append(prepared("expected_send_at", row.expected_send_at))
    event = Event(
        "delivery.published",
        f"{row.describe_light()} for {_who(row)} published to the network server.",
        data=_data(row, State.PUBLISHED, attempt=row.attempts + 1),
    )
    # Not waited onto the disk: a claim lost with a crashed database only publishes the
    # same downlink again (redeliveries are harmless, see above).
    return emit_if_changed(change, params, row.node.testbed, event, durable=False) is not None


def backoff(attempts: int) -> dt.timedelta:
    """The wait before attempt ``attempts + 1``: exponential, capped."""
    seconds = settings.DELIVERY_RETRY_BACKOFF_S * 2 ** max(attempts - 1, 0)
    return dt.timedelta(seconds=min(seconds, settings.DELIVERY_RETRY_BACKOFF_MAX_S))


def _publish_failed(row: NodeConfiguration, claimed_at: dt.datetime, error: str, *, fresh_id: bool = False) -> Attempt:
    """Back to queued for another attempt (or failed after the last).

    ``fresh_id``: the message may still reach the network server (paho re-sends it after
    reconnecting), whose answer may be lost with the listener's session and which never
    answers one id twice: the next attempt goes under a new downlink id, so it cannot be
    taken for a duplicate of the first. An answer to the old id then matches nothing.
    """
    attempts = row.attempts + 1
    claimed = NodeConfiguration.objects.filter(pk=row.pk, state=State.PUBLISHED, published_at=claimed_at)
    testbed = row.node.testbed
    if attempts >= settings.DELIVERY_MAX_ATTEMPTS:
        with transaction.atomic():
            if claimed.update(
                state=State.FAILED,
                published_at=None,
                failed_at=timezone.now(),
                attempts=attempts,
                reason="broker unreachable",
            ):
                emit(
                    testbed,
                    "delivery.failed",
                    f"{row.describe_light()} for {_who(row)} failed: broker unreachable after {attempts} attempts.",
                    level=Level.ERROR,
                    data=_data(row, State.FAILED, reason="broker unreachable", error=error, attempts=attempts),
                )
        return Attempt("failed", detail=error)
    with transaction.atomic():
        pacing.lock_schedule(testbed)
        slot = pacing.plan(testbed, [len(bytes(row.payload))], not_before=timezone.now() + backoff(attempts))[0]
        reason = (
            f"broker unreachable; attempt {attempts + 1} of {settings.DELIVERY_MAX_ATTEMPTS} at {_local(slot.send_at)}"
        )
        ids = {"downlink_id": uuid.uuid4()} if fresh_id else {}
        renamed = {"downlink_id": str(ids["downlink_id"]), "previous_downlink_id": str(row.downlink_id)} if ids else {}
        if not claimed.update(
            state=State.QUEUED,
            published_at=None,
            attempts=attempts,
            reason=reason,
            expected_send_at=slot.send_at,
            airtime_ms=slot.airtime_ms,
            **ids,
        ):
            return Attempt("skipped", detail="changed meanwhile")  # e.g. a txack proved it went out after all
        emit(
            testbed,
            "delivery.retry",
            f"{row.describe_light()} for {_who(row)} not published ({error}); next attempt at {_local(slot.send_at)}.",
            level=Level.WARNING,
            data={
                **_data(row, State.QUEUED, reason=reason, next_attempt_at=slot.send_at.isoformat(), attempts=attempts),
                **renamed,
            },
        )
    return Attempt("retry", retry_at=slot.send_at, detail=error)


# --- what the network server and the node report (the listener)


def mark_sent(node: Node, downlink_id: uuid.UUID) -> str:
    """The network server transmitted the downlink (ChirpStack ``txack``)."""
    row = NodeConfiguration.objects.select_related("node__testbed").filter(downlink_id=downlink_id, node=node).first()
    if row is None:
        return "unknown_downlink"
    # A queued row counts too: the broker may have delivered a publish we took for failed.
    with transaction.atomic():
        if not NodeConfiguration.objects.filter(pk=row.pk, state__in=(State.QUEUED, State.PUBLISHED)).update(
            state=State.SENT, sent_at=timezone.now(), reason=""
        ):
            return "duplicate"
        emit(
            row.node.testbed,
            "delivery.sent",
            f"{row.describe_light()} sent to {_who(row)} by the gateway.",
            data=_data(row, State.SENT),
        )
    return "handled"


def mark_queued_by_network_server(node: Node, downlink_id: uuid.UUID) -> str:
    """The network server has the downlink in its queue (The Things Stack's ``down/queued``).

    A row already published needs nothing more. A row put back to queued (the broker's
    acknowledgement was lost, so we took the publish for failed) is published after all.
    """
    row = NodeConfiguration.objects.select_related("node__testbed").filter(downlink_id=downlink_id, node=node).first()
    if row is None:
        return "unknown_downlink"
    with transaction.atomic():
        if not NodeConfiguration.objects.filter(pk=row.pk, state=State.QUEUED).update(
            state=State.PUBLISHED, published_at=timezone.now(), reason=""
        ):
            return "handled" if row.state == State.PUBLISHED else "duplicate"
        emit(
            row.node.testbed,
            "delivery.published",
            f"{row.describe_light()} for {_who(row)} is in the network server's queue after all.",
            data=_data(row, State.PUBLISHED),
        )
    return "handled"


def _matches(row: NodeConfiguration, report: codec.ConfigReport) -> bool:
    light = row.light
    if report.modulation != light.modulation:
        return False
    if isinstance(light, codec.PwmLight):
        return report.duty_or_amplitude_pct == light.duty_cycle_pct
    if isinstance(light, codec.SineLight):
        return report.duty_or_amplitude_pct == light.amplitude_pct and report.phase_deg == light.phase_deg
    return True


def _frequency_gap(row: NodeConfiguration, report: codec.ConfigReport) -> int:
    """How far (mHz) the achieved frequency is from the row's requested one."""
    return abs(row.frequency_hz * 1000 - report.achieved_frequency_mhz) if row.frequency_hz else 0


def _reported(report: codec.ConfigReport) -> str:
    hz = report.achieved_frequency_mhz / 1000
    if report.modulation == codec.Modulation.PWM:
        return f"PWM {hz:g} Hz, {report.duty_or_amplitude_pct} %"
    if report.modulation == codec.Modulation.SIN:
        return f"sine {hz:g} Hz, {report.duty_or_amplitude_pct} %, {report.phase_deg}°"
    return "off"


def apply_report(node: Node, report: codec.ConfigReport, *, event_id: str = "") -> str:
    """The node's fPort 2 report: the oldest configuration on its way to it is applied or failed.

    Reports come in the order the downlinks went out; an applied report is matched to
    the pending row whose light it shows, when there is one. A report without the
    network server's uplink id is only ever matched that way.
    """
    if event_id and NodeConfiguration.objects.filter(report_event_id=event_id).exists():
        return "duplicate"
    pending = list(
        NodeConfiguration.objects.select_related("node__testbed")
        .filter(node=node, state__in=(State.PUBLISHED, State.SENT))
        .order_by("published_at", "pk")
    )
    testbed = node.testbed
    if report.result == codec.ReportResult.APPLIED and not any(_matches(row, report) for row in pending):
        late = _timed_out_row_shown(node, report)
        if late is not None:
            return _apply_late(late, report, event_id)
    if not pending:
        emit(
            testbed,
            "delivery.unexpected_report",
            f"{node.name} ({node.dev_eui}) reported {_reported(report)} ({report.result.label}) "
            "with no configuration on its way to it.",
            level=Level.WARNING,
            data={"dev_eui": node.dev_eui, "result": report.result.label, "event_id": event_id},
        )
        return "unexpected"
    row = pending[0]
    if report.result == codec.ReportResult.APPLIED:
        # Of the rows whose light it shows, the one whose frequency is nearest the achieved
        # one (the oldest of equals): with a report lost, two rows of one duty cycle are pending.
        candidates = [candidate for candidate in pending if _matches(candidate, report)]
        row = min(candidates, key=lambda candidate: _frequency_gap(candidate, report)) if candidates else row
    if not event_id and not (report.result == codec.ReportResult.APPLIED and _matches(row, report)):
        # A report the network server gave no id cannot be told from a replayed or forged
        # one: it may only confirm the downlink whose light it shows, never fail a row.
        emit(
            testbed,
            "delivery.unmatched_report",
            f"{node.name} ({node.dev_eui}) reported {_reported(report)} ({report.result.label}) without an "
            "uplink id, matching no configuration on its way to it; nothing was changed.",
            level=Level.WARNING,
            data={"dev_eui": node.dev_eui, "result": report.result.label},
        )
        return "unmatched"
    now = timezone.now()
    if report.result == codec.ReportResult.APPLIED and _matches(row, report):
        changes = {
            "state": State.APPLIED,
            "applied_at": now,
            "achieved_frequency_mhz": report.achieved_frequency_mhz,
            "reason": "",
        }
        kind, level = "delivery.applied", Level.INFO
        message = f"{_who(row)} applied {row.describe_light()}; it generates {report.achieved_frequency_hz:g} Hz."
    else:
        reason = NODE_REASONS.get(
            report.result, f"the node shows {_reported(report)}, not the requested {row.describe_light()}"
        )
        changes = {"state": State.FAILED, "failed_at": now, "reason": reason}
        kind, level = "delivery.failed", Level.ERROR
        message = f"{row.describe_light()} for {_who(row)} failed: {reason}."
    try:
        with transaction.atomic():
            if not NodeConfiguration.objects.filter(pk=row.pk, state__in=(State.PUBLISHED, State.SENT)).update(
                report_event_id=event_id, **changes
            ):
                return "duplicate"
            emit(
                testbed,
                kind,
                message,
                level=level,
                data=_data(
                    row,
                    changes["state"],
                    result=report.result.label,
                    achieved_frequency_hz=report.achieved_frequency_hz,
                    reason=changes.get("reason", ""),
                ),
            )
    except IntegrityError:  # the same report, handled by another listener at the same moment
        return "duplicate"
    return "handled"


def _timed_out_row_shown(node: Node, report: codec.ConfigReport) -> NodeConfiguration | None:
    """Of the node's rows failed for want of news since its last applied one, the one whose
    light the report shows (the nearest frequency; the newest of equals), if any."""
    last_applied = NodeConfiguration.objects.filter(node=node, state=State.APPLIED).aggregate(at=Max("published_at"))[
        "at"
    ]
    rows = NodeConfiguration.objects.select_related("node__testbed").filter(
        node=node, state=State.FAILED, reason__in=TIMED_OUT_REASONS, published_at__isnull=False
    )
    if last_applied is not None:
        rows = rows.filter(published_at__gt=last_applied)
    shown = [row for row in rows.order_by("-published_at", "-pk")[:LATE_REPORT_CANDIDATES] if _matches(row, report)]
    return min(shown, key=lambda row: _frequency_gap(row, report)) if shown else None


def _apply_late(row: NodeConfiguration, report: codec.ConfigReport, event_id: str) -> str:
    """The node reports the light of a row the platform had given up on: it is applied after all."""
    given_up = row.reason
    try:
        with transaction.atomic():
            if not NodeConfiguration.objects.filter(pk=row.pk, state=State.FAILED, reason=given_up).update(
                state=State.APPLIED,
                applied_at=timezone.now(),
                failed_at=None,
                achieved_frequency_mhz=report.achieved_frequency_mhz,
                reason="",
                report_event_id=event_id,
            ):
                return "duplicate"
            emit(
                row.node.testbed,
                "delivery.applied",
                f"{_who(row)} applied {row.describe_light()} after all (it had been failed: {given_up}); "
                f"it generates {report.achieved_frequency_hz:g} Hz.",
                level=Level.WARNING,
                data=_data(
                    row,
                    State.APPLIED,
                    result=report.result.label,
                    achieved_frequency_hz=report.achieved_frequency_hz,
                    late=True,
                    failed_for=given_up,
                ),
            )
    except IntegrityError:  # the same report, handled by another listener at the same moment
        return "duplicate"
    return "handled"


def fail_downlink(node: Node, downlink_id: uuid.UUID | None, reason: str, *, detail: dict | None = None) -> str:
    """The network server says it will not deliver the downlink (``log`` error, ``ack`` not acknowledged).

    Without a downlink id (ChirpStack's ``DOWNLINK_GATEWAY``), the node's oldest
    downlink not yet transmitted is the one.
    """
    rows = NodeConfiguration.objects.select_related("node__testbed").filter(node=node)
    if downlink_id is not None:
        row = rows.filter(downlink_id=downlink_id).first()
    else:
        row = rows.filter(state=State.PUBLISHED).order_by("published_at", "pk").first()
    if row is None:
        return "unknown_downlink"
    return "handled" if _fail(row, reason, detail=detail) else "duplicate"


def _fail(row: NodeConfiguration, reason: str, *, from_states=PENDING_STATES, detail: dict | None = None) -> bool:
    with transaction.atomic():
        if not NodeConfiguration.objects.filter(pk=row.pk, state__in=from_states).update(
            state=State.FAILED, failed_at=timezone.now(), reason=reason
        ):
            return False
        emit(
            row.node.testbed,
            "delivery.failed",
            f"{row.describe_light()} for {_who(row)} failed: {reason}.",
            level=Level.ERROR,
            data=_data(row, State.FAILED, reason=reason, **(detail or {})),
        )
    return True


# --- cancelling (the API)


@dataclass(frozen=True)
class Cancelled:
    cancelled: int
    on_their_way: int


def cancel(configuration: Configuration, *, user) -> Cancelled:
    """Fail every node configuration still queued; those already published go on."""
    reason = f"cancelled by {getattr(user, 'username', '') or 'the system'}"
    with transaction.atomic():
        rows = NodeConfiguration.objects.filter(configuration=configuration)
        queued = list(rows.filter(state=State.QUEUED).select_for_update().values_list("pk", flat=True))
        cancelled = NodeConfiguration.objects.filter(pk__in=queued, state=State.QUEUED).update(
            state=State.FAILED, failed_at=timezone.now(), reason=reason
        )
        on_their_way = rows.filter(state__in=(State.PUBLISHED, State.SENT)).count()
        if cancelled:
            emit(
                configuration.testbed,
                "configuration.cancelled",
                f"Configuration #{configuration.pk}: {cancelled} queued downlink(s) cancelled"
                + (f"; {on_their_way} already on their way go on." if on_their_way else "."),
                actor=user,
                level=Level.WARNING,
                data={
                    "configuration": configuration.pk,
                    "node_configurations": queued,
                    "state": State.FAILED,
                    "reason": reason,
                },
            )
    return Cancelled(cancelled, on_their_way)


def fail_unfinished_of_retired(sender, *, node, user, **kwargs) -> int:
    """``nodes.signals.node_retired``: the node's configurations still on their way fail."""
    rows = NodeConfiguration.objects.filter(node=node, state__in=PENDING_STATES)
    failed = list(rows.select_for_update().values_list("pk", flat=True))
    if not failed:
        return 0
    reason = "the node was retired"
    NodeConfiguration.objects.filter(pk__in=failed).update(state=State.FAILED, failed_at=timezone.now(), reason=reason)
    emit(
        node.testbed,
        "delivery.failed",
        f"{len(failed)} configuration(s) of {node.name} ({node.dev_eui}) failed: {reason}.",
        actor=user,
        level=Level.WARNING,
        data={"dev_eui": node.dev_eui, "node_configurations": failed, "state": State.FAILED, "reason": reason},
    )
    return len(failed)


# --- the listener's sweeps


def expire_overdue(now: dt.datetime | None = None) -> int:
    """Fail downlinks the network server never transmitted, and sent ones the node never reported."""
    now = now or timezone.now()
    rules = [
        (
            State.PUBLISHED,
            "published_at",
            settings.DELIVERY_SEND_TIMEOUT_S,
            NOT_SENT_REASON,
        ),
        (State.SENT, "sent_at", settings.DELIVERY_REPORT_TIMEOUT_S, NO_REPORT_REASON),
    ]
    failed = 0
    for state, stamp, timeout_s, reason in rules:
        cutoff = now - dt.timedelta(seconds=timeout_s)
        overdue = NodeConfiguration.objects.select_related("node__testbed").filter(
            state=state, **{f"{stamp}__lt": cutoff}
        )
        for row in overdue[:500]:
            with transaction.atomic():
                if NodeConfiguration.objects.filter(pk=row.pk, state=state, **{f"{stamp}__lt": cutoff}).update(
                    state=State.FAILED, failed_at=now, reason=reason
                ):
                    failed += 1
                    emit(
                        row.node.testbed,
                        "delivery.failed",
                        f"{row.describe_light()} for {_who(row)} failed: {reason} within {timeout_s:g} s.",
                        level=Level.ERROR,
                        data=_data(row, State.FAILED, reason=reason),
                    )
    return failed


def reschedule_lost(now: dt.datetime | None = None) -> list[tuple[int, dt.datetime]]:
    """Queued rows whose task should have run long ago (a worker died with it): new slots.

    Returns ``(pk, expected_send_at)`` of the rows to enqueue again.
    """
    now = now or timezone.now()
    cutoff = now - dt.timedelta(seconds=settings.DELIVERY_SWEEP_GRACE_S)
    lost = (
        NodeConfiguration.objects.filter(state=State.QUEUED, expected_send_at__lt=cutoff)
        .select_related("node__testbed")
        .order_by("expected_send_at", "pk")[:1000]
    )
    again: list[tuple[int, dt.datetime]] = []
    for rows in _by_testbed(lost):
        testbed = rows[0].node.testbed
        with transaction.atomic():
            pacing.lock_schedule(testbed)
            slots = pacing.plan(testbed, [len(bytes(row.payload)) for row in rows])
            moved = 0
            for row, slot in zip(rows, slots, strict=True):
                if NodeConfiguration.objects.filter(
                    pk=row.pk, state=State.QUEUED, expected_send_at=row.expected_send_at
                ).update(expected_send_at=slot.send_at, airtime_ms=slot.airtime_ms):
                    again.append((row.pk, slot.send_at))
                    moved += 1
            if moved:
                emit(
                    testbed,
                    "delivery.rescheduled",
                    f"{moved} queued downlink(s) were overdue (no worker ran them); rescheduled from "
                    f"{_local(slots[0].send_at)}.",
                    level=Level.WARNING,
                    data={"node_configurations": [pk for pk, _ in again[-moved:]]},
                )
    return again


def _by_testbed(rows: Iterable[NodeConfiguration]) -> list[list[NodeConfiguration]]:
    """Rows (with ``node__testbed`` selected) grouped by testbed, each group in the given order."""
    groups: dict[int, list[NodeConfiguration]] = {}
    for row in rows:
        groups.setdefault(row.node.testbed_id, []).append(row)
    return list(groups.values())


# --- after the broker lost the listener's session


def recover_lost_outcomes(before: dt.datetime, now: dt.datetime | None = None) -> list[tuple[int, dt.datetime]]:
    """Publish again the rows whose outcome may have been dropped with a lost listener session.

    ``before``: when the listener's resubscription was acknowledged; rows published (or
    sent) before then and still published or sent may have had their txack or report
    dropped. Returns ``(pk, expected_send_at)`` of the rows to enqueue again.
    """
    now = now or timezone.now()
    at_risk = (
        NodeConfiguration.objects.filter(state__in=(State.PUBLISHED, State.SENT))
        .filter(Q(published_at__lt=before) | Q(published_at__isnull=True, sent_at__lt=before))
        .select_related("node__testbed")
        .order_by("published_at", "pk")[:5000]
    )
    again: list[tuple[int, dt.datetime]] = []
    for rows in _by_testbed(at_risk):
        testbed = rows[0].node.testbed
        with transaction.atomic():
            pacing.lock_schedule(testbed)
            # Each node's newest configuration that has not failed: an older row is superseded.
            newest = dict(
                NodeConfiguration.objects.filter(node_id__in={row.node_id for row in rows})
                .exclude(state=State.FAILED)
                .values("node_id")
                .annotate(newest=Max("pk"))
                .values_list("node_id", "newest")
            )
            superseded = [row for row in rows if newest.get(row.node_id, row.pk) > row.pk]
            for row in superseded:
                _fail(
                    row,
                    "outcome unknown: its answer was lost with the broker's session, and a later configuration "
                    "of the node replaced it",
                    from_states=(row.state,),
                )
            rows = [row for row in rows if newest.get(row.node_id, row.pk) <= row.pk]
            if not rows:
                continue
            slots = pacing.plan(testbed, [len(bytes(row.payload)) for row in rows])
            republished = []
            for row, slot in zip(rows, slots, strict=True):
                fresh = uuid.uuid4()
                reason = f"outcome lost with the broker's session; published again at {_local(slot.send_at)}"
                if NodeConfiguration.objects.filter(
                    pk=row.pk, state=row.state, published_at=row.published_at, downlink_id=row.downlink_id
                ).update(
                    state=State.QUEUED,
                    downlink_id=fresh,
                    published_at=None,
                    sent_at=None,
                    attempts=row.attempts + 1,
                    reason=reason,
                    expected_send_at=slot.send_at,
                    airtime_ms=slot.airtime_ms,
                ):
                    again.append((row.pk, slot.send_at))
                    republished.append(
                        {
                            "node_configuration": row.pk,
                            "was": row.state,
                            "downlink_id": str(fresh),
                            "previous_downlink_id": str(row.downlink_id),
                        }
                    )
            if republished:
                emit(
                    testbed,
                    "delivery.republished",
                    f"The broker lost the listener's session: {len(republished)} downlink(s) whose outcome may have "
                    f"been dropped are published again from {_local(slots[0].send_at)}.",
                    level=Level.WARNING,
                    data={"node_configurations": republished, "state": State.QUEUED},
                )
    return again


# --- planning hooks (configs.services)


def schedule(testbed: Testbed, payloads: Iterable[bytes]) -> list[pacing.Slot]:
    """Slots for new downlinks; the caller holds the testbed's lock (see ``configs.services``)."""
    return pacing.plan(testbed, [len(payload) for payload in payloads])
