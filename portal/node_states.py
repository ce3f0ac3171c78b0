"""What the pages show of a node's state: its lights and its health, in words and as CSS classes.

The same words reach a page twice: rendered in its HTML, and as JSON (``as_json``) when a
live page asks for the states of nodes a trace event named. Classes carry the state for
glyphs and colours; every state also has its word (colour is never the only signal).
"""

from __future__ import annotations

import datetime as dt
from collections.abc import Iterable
from typing import NamedTuple

from django.db.models import QuerySet
from django.utils import timezone

from configs.choices import Modulation
from configs.services import Light, NodeLights, lights_of
from nodes.models import Node

BATTERY_LOW_MV = 3000  # below this a node's battery is called low (mV)
SILENT_AFTER_S = 900  # no uplink for this long: the node is called silent (s; three alive periods of 300 s)
STATES_PER_REQUEST = 200  # DevEUIs a live page may ask about in one request


class NodeRow(NamedTuple):
    """What a state reads of a node, for a page of a thousand nodes: a tuple is read several times
    faster than a model instance is built (``node_rows``)."""

    pk: int
    name: str
    dev_eui: str
    x: float | None
    y: float | None
    enabled: bool
    retired_at: dt.datetime | None
    last_seen_at: dt.datetime | None
    battery_mv: int | None
    temperature_c: float | None


def node_rows(nodes: QuerySet[Node]) -> list[NodeRow]:
    return [NodeRow(*values) for values in nodes.values_list(*NodeRow._fields)]


def ago(delta: dt.timedelta) -> str:
    """A past moment as a person says it, in its largest unit ("3 minutes ago"); cheaper than
    Django's ``timesince``, which a page of a thousand nodes would call a thousand times."""
    seconds = max(int(delta.total_seconds()), 0)
    for unit, size in (("day", 86_400), ("hour", 3_600), ("minute", 60)):
        if seconds >= size:
            count = seconds // size
            return f"{count} {unit}{'s' if count != 1 else ''} ago"
    return "just now"


class NodeState:
    """A node with its lights, and every word and class the pages show of them (worked out once)."""

    __slots__ = (
        "node", "current", "pending", "light", "current_text", "pending_text", "seen", "seen_text",
        "battery_low", "battery_text", "temperature_text", "classes", "summary",
    )  # fmt: skip

    def __init__(self, node: Node | NodeRow, current: Light | None, pending: Light | None, now=None):
        self.node, self.current, self.pending = node, current, pending
        # The light: lit, off or unknown (never configured) — the glyph's fill.
        if current is None:
            self.light, self.current_text = "unknown", "never configured"
        else:
            self.light = "off" if current.modulation == Modulation.OFF else "lit"
            self.current_text = current.describe_light()
        self.pending_text = f"{pending.describe_light()} ({pending.state})" if pending else ""
        # The health: seen recently, silent or never; the battery.
        seen_at = node.last_seen_at
        if seen_at is None:
            self.seen, self.seen_text = "never", "never seen"
        else:
            since = (now or timezone.now()) - seen_at
            self.seen = "silent" if since.total_seconds() > SILENT_AFTER_S else "recent"
            self.seen_text = f"silent, last seen {ago(since)}" if self.seen == "silent" else f"seen {ago(since)}"
        mv = node.battery_mv
        self.battery_low = mv is not None and mv < BATTERY_LOW_MV
        self.battery_text = (
            "battery unknown" if mv is None else f"battery {mv} mV" + (" (low)" if self.battery_low else "")
        )
        self.temperature_text = "unknown" if node.temperature_c is None else f"{node.temperature_c:.1f} °C"
        classes = [f"light-{self.light}", f"seen-{self.seen}"]
        summary = [f"{node.name}: {self.current_text}"]
        if pending:
            classes.append(f"pending pending-{pending.state}")
            summary.append(f"about to show {self.pending_text}")
        summary += [self.seen_text, self.battery_text]
        if self.battery_low:
            classes.append("battery-low")
        if not node.enabled:
            classes.append("disabled")
            summary.append("disabled")
        if node.retired_at:
            classes.append("retired")
            summary.append("retired")
        self.classes = " ".join(classes)  # of the node's glyph or row
        self.summary = "; ".join(summary)  # everything in one line: a glyph's title, a screen reader's label

    def as_json(self) -> dict:
        return {
            "classes": self.classes,
            "summary": self.summary,
            "current": self.current_text,
            "pending": self.pending_text,
            "seen": self.seen_text,
            "battery": self.battery_text,
            "temperature": self.temperature_text,
            "last_seen": self.node.last_seen_at.isoformat() if self.node.last_seen_at else "",
        }


def states_of(nodes: Iterable[Node | NodeRow], *, among: QuerySet[Node] | None = None) -> list[NodeState]:
    """The states of ``nodes`` (already loaded), in their order: two queries for all of them.

    ``among``: an unsliced queryset that holds them (a whole testbed), asked instead of a
    list of a thousand ids.
    """
    nodes = list(nodes)
    if not nodes:
        return []
    holders = among if among is not None else Node.objects.filter(pk__in=[node.pk for node in nodes])
    lights = lights_of(holders)
    none = NodeLights(None, None)
    now = timezone.now()
    return [
        NodeState(node, found.current, found.pending, now) for node in nodes for found in [lights.get(node.pk, none)]
    ]
