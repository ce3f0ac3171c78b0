"""Planning light configurations: the operation the API, admin and portal call.

A request names a modulation, base parameters, an ordered list of nodes and an
optional step per parameter; node *i* gets base + *i* × step. Everything is
checked before anything is written — ranges (no silent wrapping), node
eligibility, fingerprint uniqueness — and then the configuration and all its
node rows are saved in one transaction: all or nothing.
"""

from __future__ import annotations

import datetime as dt
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass, field
from functools import partial

from django.core.exceptions import ValidationError
from django.db import connection, transaction
from django.db.models import OuterRef, Subquery
from django.utils import timezone

from configs import codec, delivery, pacing, tasks
from configs.choices import PARAMETERS, PENDING_STATES, Modulation, Parameter, State
from configs.models import Configuration, NodeConfiguration, describe, light_from_parameters
from nodes.models import Node, Testbed
from vlp_site.trace.choices import Level
from vlp_site.trace.services import Event, emit_many


class PlanningError(ValidationError):
    """A configuration request that cannot be planned; ``errors`` maps fields to messages.

    A Django ``ValidationError``, so the API's error handler answers it as field-level
    400s like every other service error.
    """

    def __init__(self, errors: Mapping[str, list[str]]):
        super().__init__({key: list(messages) for key, messages in errors.items()})

    @property
    def errors(self) -> dict[str, list[str]]:
        return self.message_dict


@dataclass
class _Errors:
    by_field: dict[str, list[str]] = field(default_factory=dict)

    def add(self, key: str, message: str) -> None:
        self.by_field.setdefault(key, []).append(message)

    def raise_if_any(self) -> None:
        if self.by_field:
            raise PlanningError(self.by_field)


def fingerprint(light: codec.LightConfig) -> tuple | None:
    """What a receiver tells nodes apart by; an unlit node has none."""
    if isinstance(light, codec.PwmLight):
        return ("pwm", light.frequency_hz, light.duty_cycle_pct)
    if isinstance(light, codec.SineLight):
        return ("sin", light.frequency_hz, light.amplitude_pct, light.phase_deg)
    return None


def current_lights(testbed: Testbed) -> dict[int, NodeConfiguration]:
    """Each node's latest applied configuration (its current light), by node id."""
    return _latest_per_node(testbed, (State.APPLIED,))


def intended_lights(testbed: Testbed) -> dict[int, NodeConfiguration]:
    """Each node's light once pending deliveries land: its latest configuration that has not failed."""
    return _latest_per_node(testbed, (*PENDING_STATES, State.APPLIED))


def _latest_per_node(testbed: Testbed, states: Sequence[str]) -> dict[int, NodeConfiguration]:
    # Two queries whatever the size of the history: each node's newest row id by an
    # index-backed correlated subquery (one probe per node), then those rows.
    newest = (
        NodeConfiguration.objects.filter(node=OuterRef("pk"), state__in=states)
        .order_by("-queued_at", "-pk")
        .values("pk")[:1]
    )
    ids = (
        Node.objects.filter(testbed=testbed, retired_at__isnull=True)
        .order_by()
        .annotate(newest=Subquery(newest))
        .values_list("newest", flat=True)
    )
    rows = NodeConfiguration.objects.filter(pk__in=[pk for pk in ids if pk is not None]).select_related("node")
    return {row.node_id: row for row in rows}


# Other nodes' intended lights at the requested frequencies, in SQL rather than the ORM:
# this runs inside every POST's transaction (under the testbed's lock), and building and
# compiling the equivalent queryset (a correlated NOT EXISTS) cost about 3 ms of CPU per
# request, several times the query itself. Starts from the few rows at those
# frequencies (indexed) and keeps a row only if no newer non-failed row of its node
# exists, instead of probing every node of the testbed.
_INTENDED_AT_SQL = """
SELECT r.modulation, r.frequency_hz, r.duty_cycle_pct, r.amplitude_pct, r.phase_deg, n.name, n.dev_eui
FROM configs_nodeconfiguration r JOIN nodes_node n ON n.id = r.node_id
WHERE n.testbed_id = %s AND n.retired_at IS NULL AND r.state IN ({states}) AND r.frequency_hz IN ({frequencies})
  AND r.node_id NOT IN ({excluded})
  AND NOT EXISTS (
    SELECT 1 FROM configs_nodeconfiguration newer
    WHERE newer.node_id = r.node_id AND newer.state IN ({states})
      AND (newer.queued_at > r.queued_at OR (newer.queued_at = r.queued_at AND newer.id > r.id))
  )
"""


def _intended_at(
    testbed: Testbed, frequencies: Collection[int], exclude_node_ids: Collection[int]
) -> list[tuple[codec.LightConfig, str, str]]:
    """Other nodes' intended lights at one of ``frequencies``, as ``(light, node name, DevEUI)``:
    the only ones a request can clash with."""
    if not frequencies:
        return []
    states = [state.value for state in (*PENDING_STATES, State.APPLIED)]
    excluded = list(exclude_node_ids) or [0]  # ids start at 1: excludes nothing
    sql = _INTENDED_AT_SQL.format(
        states=", ".join(["%s"] * len(states)),
        frequencies=", ".join(["%s"] * len(frequencies)),
        excluded=", ".join(["%s"] * len(excluded)),
    )
    with connection.cursor() as cursor:
        cursor.execute(sql, [testbed.pk, *states, *frequencies, *excluded, *states])
        return [(light_from_parameters(*values), name, dev_eui) for *values, name, dev_eui in cursor.fetchall()]


def _resolve(
    modulation: str, base: Mapping[str, int | None], step: Mapping[str, int], index: int
) -> dict[str, int | None]:
    values: dict[str, int | None] = {p.value: None for p in Parameter}
    for parameter in PARAMETERS[Modulation(modulation)]:
        value = base.get(parameter)
        values[parameter] = None if value is None else value + index * step.get(parameter, 0)
    return values


def _check_request(modulation, base, step, nodes, errors: _Errors) -> None:
    if modulation not in Modulation.values:
        errors.add("modulation", f"{modulation!r} is not one of {', '.join(Modulation.values)}.")
        errors.raise_if_any()
    accepted = PARAMETERS[Modulation(modulation)]
    for parameter in Parameter.values:
        if parameter in accepted:
            continue
        if base.get(parameter) is not None:
            errors.add(parameter, f"{parameter} does not apply to {modulation}.")
    for parameter in accepted:
        if parameter != Parameter.PHASE_DEG and base.get(parameter) is None:
            errors.add(parameter, f"{parameter} is required for {modulation}.")
    for parameter, value in step.items():
        if parameter not in accepted:
            errors.add(
                "step",
                f"{parameter} cannot be stepped for {modulation}; it takes {', '.join(accepted) or 'no parameters'}.",
            )
        elif isinstance(value, bool) or not isinstance(value, int):
            errors.add("step", f"the step of {parameter} must be an integer, not {value!r}.")
    if not nodes:
        errors.add("nodes", "Name at least one node.")
    seen: set[int] = set()
    for node in nodes:
        if node.pk in seen:
            errors.add("nodes", f"{node.name} ({node.dev_eui}) is listed twice.")
        seen.add(node.pk)


def _check_nodes(testbed: Testbed, nodes: Sequence[Node], errors: _Errors) -> None:
    for node in nodes:
        if node.testbed_id != testbed.pk:
            errors.add("nodes", f"{node.name} ({node.dev_eui}) is not a node of testbed {testbed.slug}.")
        elif node.retired_at is not None:
            errors.add("nodes", f"{node.name} ({node.dev_eui}) is retired.")
        elif not node.enabled:
            errors.add("nodes", f"{node.name} ({node.dev_eui}) is disabled.")


def _check_fingerprints(testbed: Testbed, planned: list[tuple[Node, codec.LightConfig]], errors: _Errors) -> None:
    owner: dict[tuple, str] = {}
    planned_ids = {node.pk for node, _ in planned}
    frequencies = {light.frequency_hz for _, light in planned if fingerprint(light) is not None}
    for light, name, dev_eui in _intended_at(testbed, frequencies, planned_ids):
        key = fingerprint(light)
        if key is not None:
            owner[key] = f"{name} ({dev_eui}), which already shows it"
    for node, light in planned:
        key = fingerprint(light)
        if key is None:
            continue
        if key in owner:
            errors.add(
                "nodes",
                f"{node.name} ({node.dev_eui}) would show {describe(light)}, the same fingerprint as {owner[key]}; "
                "change the base or the step, or allow duplicates.",
            )
        else:
            owner[key] = f"{node.name} ({node.dev_eui}) in this request"


def create_configuration(*, testbed: Testbed, user, **request) -> Configuration:
    """Validate and save a configuration (``request``: the fields of ``_create_configuration``).

    A request that cannot be planned raises ``PlanningError``, saves nothing and is
    traced as ``configuration.rejected`` with the errors, so the trace shows what was
    refused and why (thesis 5.6: the system log reports every outcome).
    """
    try:
        return _create_configuration(testbed=testbed, user=user, **request)
    except PlanningError as exc:
        _trace_rejection(testbed, user, request, exc)
        raise


def _trace_rejection(testbed: Testbed, user, request: Mapping, exc: PlanningError) -> None:
    errors = exc.errors
    first = next(iter(errors.values()), [""])[0]
    more = sum(len(messages) for messages in errors.values()) - 1
    nodes = request.get("nodes") or []
    emit_many(
        testbed,
        [
            Event(
                "configuration.rejected",
                f"Configuration rejected ({request.get('modulation', '?')}, {len(nodes)} node(s)): {first}"
                + (f" (and {more} more)" if more > 0 else ""),
                level=Level.WARNING,
                data={
                    "errors": errors,
                    "modulation": request.get("modulation"),
                    "nodes": [getattr(node, "dev_eui", str(node)) for node in nodes],
                },
            )
        ],
        actor=user,
    )


def _create_configuration(
    *,
    testbed: Testbed,
    user,
    modulation: str,
    nodes: Sequence[Node],
    frequency_hz: int | None = None,
    duty_cycle_pct: int | None = None,
    amplitude_pct: int | None = None,
    phase_deg: int | None = None,
    step: Mapping[str, int] | None = None,
    allow_duplicates: bool = False,
    note: str = "",
) -> Configuration:
    """Validate and save a configuration with one ``NodeConfiguration`` per node, in order.

    Raises ``PlanningError`` and saves nothing when any node cannot be configured.
    """
    step = dict(step or {})
    base = {
        Parameter.FREQUENCY_HZ: frequency_hz,
        Parameter.DUTY_CYCLE_PCT: duty_cycle_pct,
        Parameter.AMPLITUDE_PCT: amplitude_pct,
        Parameter.PHASE_DEG: phase_deg,
    }
    if modulation == Modulation.SIN and phase_deg is None:
        base[Parameter.PHASE_DEG] = 0  # a sine without a phase starts at 0°
    errors = _Errors()
    _check_request(modulation, base, step, nodes, errors)
    errors.raise_if_any()
    _check_nodes(testbed, nodes, errors)

    planned: list[tuple[Node, codec.LightConfig, dict]] = []
    for index, node in enumerate(nodes):
        values = _resolve(modulation, base, step, index)
        light = light_from_parameters(modulation, **values)
        try:
            codec.validate_light(light)
        except codec.PayloadError as exc:
            errors.add(exc.field, f"{node.name} ({node.dev_eui}), node {index + 1} of {len(nodes)}: {exc.detail}.")
            continue
        planned.append((node, light, values))
    errors.raise_if_any()

    with transaction.atomic():
        # Serialise planning per testbed so two requests cannot both take a fingerprint.
        pacing.lock_schedule(testbed)
        if not allow_duplicates:
            _check_fingerprints(testbed, [(node, light) for node, light, _ in planned], errors)
            errors.raise_if_any()
        configuration = Configuration.objects.create(
            testbed=testbed,
            created_by=user if getattr(user, "is_authenticated", False) else None,
            modulation=modulation,
            step=step,
            node_order=[node.dev_eui for node in nodes],
            allow_duplicates=allow_duplicates,
            note=note,
            **{key: value for key, value in base.items() if key in PARAMETERS[Modulation(modulation)]},
        )
        payloads = [codec.encode_light(light) for _, light, _ in planned]
        try:
            slots = pacing.plan(testbed, [len(payload) for payload in payloads])
        except ValueError as exc:  # a payload too long for the data rate, or a data rate the region lacks
            errors.add("nodes", f"Cannot send to testbed {testbed.slug}: {exc}.")
            errors.raise_if_any()
        rows = NodeConfiguration.objects.bulk_create(
            NodeConfiguration(
                configuration=configuration,
                node=node,
                position=index,
                modulation=modulation,
                payload=payload,
                expected_send_at=slot.send_at,
                airtime_ms=slot.airtime_ms,
                **values,
            )
            for index, ((node, light, values), payload, slot) in enumerate(zip(planned, payloads, slots, strict=True))
        )
        # One delivery task per node (through a fan-out task for many), once the rows are
        # visible to the worker. Commit hooks run in the order they are added: this one
        # goes before the trace pushes below, so the downlinks do not wait for the browsers.
        transaction.on_commit(partial(tasks.enqueue, [(row.pk, row.expected_send_at) for row in rows]))
        emit_many(
            testbed,
            [
                Event(
                    "configuration.created",
                    _summary(configuration, planned),
                    data={"configuration": configuration.pk, "nodes": [node.dev_eui for node in nodes]},
                ),
                Event(
                    "configuration.scheduled",
                    _schedule_summary(configuration, testbed, slots),
                    data={
                        "configuration": configuration.pk,
                        "expected_completion_at": slots[-1].send_at.isoformat() if slots else None,
                        "node_configurations": [
                            {
                                "id": row.pk,
                                "dev_eui": node.dev_eui,
                                "expected_send_at": row.expected_send_at.isoformat(),
                            }
                            for row, (node, _, _) in zip(rows, planned, strict=True)
                        ],
                    },
                ),
            ],
            actor=user,
        )
    # The caller may answer with the configuration as saved, without reading it back.
    configuration.saved_rows = rows
    return configuration


def _schedule_summary(configuration: Configuration, testbed: Testbed, slots: list[pacing.Slot]) -> str:
    if not slots:
        return f"Configuration #{configuration.pk}: nothing to send."
    rate = pacing.downlink_data_rate(testbed)
    end = slots[-1].send_at + dt.timedelta(milliseconds=slots[-1].airtime_ms)
    duty = pacing.duty_cycle(testbed)
    paced = f"paced by the gateway's {duty:.0%} duty cycle" if duty < 1 else "one after another"
    return (
        f"Configuration #{configuration.pk}: {len(slots)} downlink(s) at {testbed.region} {rate}, "
        f"{slots[0].airtime_ms:.0f} ms on air each, {paced}; expected through by "
        f"{timezone.localtime(end).strftime('%H:%M:%S')}."
    )


def cancel_configuration(configuration: Configuration, *, user) -> delivery.Cancelled:
    """Cancel the configuration's node configurations that are still queued."""
    return delivery.cancel(configuration, user=user)


def _summary(configuration: Configuration, planned) -> str:
    lights = ", ".join(f"{node.name}: {describe(light)}" for node, light, _ in planned[:5])
    more = f" and {len(planned) - 5} more" if len(planned) > 5 else ""
    return f"Configuration #{configuration.pk} queued for {len(planned)} node(s) — {lights}{more}."
