"""Planning light configurations: the operation the API, admin and portal call.

A request names a modulation, base parameters, an ordered list of nodes and an
optional step per parameter; node *i* gets base + *i* × step. Everything is
checked before anything is written — ranges (no silent wrapping), node
eligibility, fingerprint uniqueness — and then the configuration and all its
node rows are saved in one transaction: all or nothing. ``plan_configuration`` is
that checking alone, saving nothing: ``create_configuration`` saves its plan, and
the preview (API and portal) shows it.
"""

from __future__ import annotations

import datetime as dt
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import partial
from typing import NamedTuple

from django.core.exceptions import ValidationError
from django.db import connection, transaction
from django.db.models import OuterRef, QuerySet, Subquery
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


class Light(NamedTuple):
    """A node configuration's light and where it stands, as ``lights_of`` reads it (a tuple, not a model
    instance: a page shows a thousand of them)."""

    id: int
    modulation: str
    frequency_hz: int | None
    duty_cycle_pct: int | None
    amplitude_pct: int | None
    phase_deg: int | None
    state: str

    def describe_light(self) -> str:
        return describe(
            light_from_parameters(
                self.modulation, self.frequency_hz, self.duty_cycle_pct, self.amplitude_pct, self.phase_deg
            )
        )


class NodeLights(NamedTuple):
    """A node's current light (latest applied configuration) and the one on its way, if any."""

    current: Light | None
    pending: Light | None  # the intended light when it is not the current one yet


def lights_of(nodes: QuerySet[Node]) -> dict[int, NodeLights]:
    """``NodeLights`` of each of ``nodes`` (a queryset: a page of a list, or a whole testbed), by node id.

    Two queries whatever the size of the history: each node's newest applied and newest
    non-failed row ids (index-backed correlated subqueries), then those rows' lights.
    """

    def newest(states):
        rows = NodeConfiguration.objects.filter(node=OuterRef("pk"), state__in=states)
        return Subquery(rows.order_by("-queued_at", "-pk").values("pk")[:1])

    ids = (
        nodes.order_by()
        .annotate(current_id=newest((State.APPLIED,)), intended_id=newest((*PENDING_STATES, State.APPLIED)))
        .values_list("pk", "current_id", "intended_id")
    )
    pairs = {pk: (current, intended) for pk, current, intended in ids}
    wanted = {row_id for pair in pairs.values() for row_id in pair if row_id is not None}
    rows = NodeConfiguration.objects.filter(pk__in=wanted).values_list(*Light._fields) if wanted else []
    lights = {row[0]: Light(*row) for row in rows}
    return {
        pk: NodeLights(lights.get(current), lights.get(intended) if intended != current else None)
        for pk, (current, intended) in pairs.items()
    }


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


@dataclass(frozen=True)
class PlannedLight:
    """One node's share of a planned configuration: its resolved parameters and light.

    ``problem`` is why this node cannot be configured so (its parameters out of
    range; ``light`` is then None); ``clash`` names the node that already takes its
    fingerprint (another node's intended light, or an earlier node of the request).
    """

    position: int
    node: Node
    values: dict[str, int | None]
    light: codec.LightConfig | None
    payload: bytes = b""
    problem: str = ""
    clash: str = ""


@dataclass
class Plan:
    """What a configuration request would do, saving nothing: each node's light in order,
    the fingerprint clashes, the errors by field, and the downlinks' slots if sent now."""

    modulation: str
    base: dict[str, int | None]
    step: dict[str, int]
    lights: list[PlannedLight]
    errors: dict[str, list[str]]
    slots: list[pacing.Slot] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.errors

    @property
    def clashes(self) -> list[PlannedLight]:
        return [planned for planned in self.lights if planned.clash]

    @property
    def expected_completion_at(self) -> dt.datetime | None:
        """When the last downlink would be on air and through, if the request were sent now."""
        if not self.slots:
            return None
        return self.slots[-1].send_at + dt.timedelta(milliseconds=self.slots[-1].airtime_ms)

    def raise_if_invalid(self) -> None:
        if self.errors:
            raise PlanningError(self.errors)


def _base(modulation, frequency_hz, duty_cycle_pct, amplitude_pct, phase_deg) -> dict[str, int | None]:
    base = {
        Parameter.FREQUENCY_HZ: frequency_hz,
        Parameter.DUTY_CYCLE_PCT: duty_cycle_pct,
        Parameter.AMPLITUDE_PCT: amplitude_pct,
        Parameter.PHASE_DEG: phase_deg,
    }
    if modulation == Modulation.SIN and phase_deg is None:
        base[Parameter.PHASE_DEG] = 0  # a sine without a phase starts at 0°
    return base


def _resolve_lights(modulation, base, step, nodes: Sequence[Node], errors: _Errors) -> list[PlannedLight]:
    lights: list[PlannedLight] = []
    for index, node in enumerate(nodes):
        values = _resolve(modulation, base, step, index)
        light = light_from_parameters(modulation, **values)
        try:
            codec.validate_light(light)
        except codec.PayloadError as exc:
            problem = f"{node.name} ({node.dev_eui}), node {index + 1} of {len(nodes)}: {exc.detail}."
            errors.add(exc.field, problem)
            lights.append(PlannedLight(index, node, values, None, problem=problem))
            continue
        lights.append(PlannedLight(index, node, values, light, payload=codec.encode_light(light)))
    return lights


def _find_clashes(testbed: Testbed, lights: list[PlannedLight]) -> list[PlannedLight]:
    """The lights with ``clash`` set where another node already takes (or would take) the fingerprint."""
    owner: dict[tuple, str] = {}
    planned_ids = {planned.node.pk for planned in lights}
    keyed = [(planned, fingerprint(planned.light) if planned.light is not None else None) for planned in lights]
    frequencies = {planned.light.frequency_hz for planned, key in keyed if key is not None}
    for light, name, dev_eui in _intended_at(testbed, frequencies, planned_ids):
        key = fingerprint(light)
        if key is not None:
            owner[key] = f"{name} ({dev_eui}), which already shows it"
    out = []
    for planned, key in keyed:
        if key is not None and key in owner:
            planned = replace(planned, clash=owner[key])
        elif key is not None:
            owner[key] = f"{planned.node.name} ({planned.node.dev_eui}) in this request"
        out.append(planned)
    return out


def plan_configuration(
    *,
    testbed: Testbed,
    modulation: str,
    nodes: Sequence[Node],
    frequency_hz: int | None = None,
    duty_cycle_pct: int | None = None,
    amplitude_pct: int | None = None,
    phase_deg: int | None = None,
    step: Mapping[str, int] | None = None,
    allow_duplicates: bool = False,
    schedule: bool = True,
) -> Plan:
    """Plan a configuration request and save nothing: the one rule of ``create_configuration``
    and of the preview.

    Node *i* of ``nodes`` gets base + *i* × step; ranges, node eligibility and fingerprint
    clashes against the testbed's other intended lights are checked. Clashes are always
    named; they are errors unless ``allow_duplicates``. With ``schedule`` the downlinks'
    slots are planned as if sent now (not reserved: ``create_configuration`` plans them
    again under the testbed's lock).
    """
    step = dict(step or {})
    base = _base(modulation, frequency_hz, duty_cycle_pct, amplitude_pct, phase_deg)
    errors = _Errors()
    _check_request(modulation, base, step, nodes, errors)
    if errors.by_field:  # a request of the wrong shape: nothing to resolve
        return Plan(modulation, base, step, [], errors.by_field)
    _check_nodes(testbed, nodes, errors)
    lights = _find_clashes(testbed, _resolve_lights(modulation, base, step, nodes, errors))
    if not allow_duplicates:
        for planned in lights:
            if planned.clash:
                errors.add(
                    "nodes",
                    f"{planned.node.name} ({planned.node.dev_eui}) would show {describe(planned.light)}, "
                    f"the same fingerprint as {planned.clash}; change the base or the step, or allow duplicates.",
                )
    slots: list[pacing.Slot] = []
    if schedule and not errors.by_field:
        try:
            slots = pacing.plan(testbed, [len(planned.payload) for planned in lights])
        except ValueError as exc:  # a payload too long for the data rate, or a data rate the region lacks
            errors.add("nodes", f"Cannot send to testbed {testbed.slug}: {exc}.")
    return Plan(modulation, base, step, lights, errors.by_field, slots)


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


def _create_configuration(*, testbed: Testbed, user, note: str = "", **request) -> Configuration:
    """Validate and save a configuration with one ``NodeConfiguration`` per node, in order
    (``request``: the fields of ``plan_configuration``).

    Raises ``PlanningError`` and saves nothing when any node cannot be configured.
    """
    modulation, nodes = request["modulation"], request["nodes"]
    allow_duplicates = request.get("allow_duplicates", False)
    with transaction.atomic():
        # Serialise planning per testbed so two requests cannot both take a fingerprint
        # or a slot: the plan is made, and saved, under the testbed's lock.
        pacing.lock_schedule(testbed)
        plan = plan_configuration(testbed=testbed, **request)
        plan.raise_if_invalid()
        planned = plan.lights
        slots = plan.slots
        configuration = Configuration.objects.create(
            testbed=testbed,
            created_by=user if getattr(user, "is_authenticated", False) else None,
            modulation=modulation,
            step=plan.step,
            node_order=[node.dev_eui for node in nodes],
            allow_duplicates=allow_duplicates,
            note=note,
            **{key: value for key, value in plan.base.items() if key in PARAMETERS[Modulation(modulation)]},
        )
        rows = NodeConfiguration.objects.bulk_create(
            NodeConfiguration(
                configuration=configuration,
                node=light.node,
                position=light.position,
                modulation=modulation,
                payload=light.payload,
                expected_send_at=slot.send_at,
                airtime_ms=slot.airtime_ms,
                **light.values,
            )
            for light, slot in zip(planned, slots, strict=True)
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
                                "dev_eui": light.node.dev_eui,
                                "expected_send_at": row.expected_send_at.isoformat(),
                            }
                            for row, light in zip(rows, planned, strict=True)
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
    lights = ", ".join(f"{item.node.name}: {describe(item.light)}" for item in planned[:5])
    more = f" and {len(planned) - 5} more" if len(planned) > 5 else ""
    return f"Configuration #{configuration.pk} queued for {len(planned)} node(s) — {lights}{more}."
