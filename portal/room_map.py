"""The overview's room map: the ceiling's plan as SVG, every placed node a link at its x, y.

Built in Python rather than in a template loop: a thousand nodes cost a template a
few tens of milliseconds, these string joins a few. Coordinates are the testbed's
metres; y grows upwards in the room and downwards in SVG, so the plan flips it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from html import escape

from django.urls import reverse
from django.utils.safestring import SafeString, mark_safe

from portal.node_states import NodeState

MAP_MARGIN_M = 0.6  # free ceiling around the outermost nodes (m)
MAP_MIN_SPAN_M = 2.0  # the smallest room the plan shows (m), so one node is not a giant
NODE_RADIUS_SHARE = 0.012  # a node's radius as a share of the plan's larger side: the same on screen in any room
LABELS_UP_TO = 150  # more nodes than this: names only in titles, or they cover each other


@dataclass(frozen=True)
class Pose:
    x: float
    y: float
    yaw: float  # radians, counter-clockwise from the room's x axis
    at: str = ""  # when, ISO 8601
    capture: int = 0  # the capture that found it


@dataclass(frozen=True)
class Plan:
    """The plan's frame: ``x0`` and ``y1`` are the room coordinates of its top-left corner."""

    x0: float
    y1: float
    width: float
    height: float

    @classmethod
    def around(cls, points: Sequence[tuple[float, float]]) -> Plan:
        if not points:
            return cls(-MAP_MIN_SPAN_M / 2, MAP_MIN_SPAN_M / 2, MAP_MIN_SPAN_M, MAP_MIN_SPAN_M)
        xs, ys = [p[0] for p in points], [p[1] for p in points]
        width = max(max(xs) - min(xs) + 2 * MAP_MARGIN_M, MAP_MIN_SPAN_M)
        height = max(max(ys) - min(ys) + 2 * MAP_MARGIN_M, MAP_MIN_SPAN_M)
        x0 = (min(xs) + max(xs)) / 2 - width / 2
        y1 = (min(ys) + max(ys)) / 2 + height / 2
        return cls(x0, y1, width, height)

    def to_svg(self, x: float, y: float) -> tuple[float, float]:
        return x - self.x0, self.y1 - y

    @property
    def radius(self) -> float:
        return max(self.width, self.height) * NODE_RADIUS_SHARE


def _f(value: float) -> str:
    return f"{value:.3f}".rstrip("0").rstrip(".")


def glyph_shapes(plan: Plan) -> str:
    """A node's shapes around its centre, the same for every node of the plan (each placed by a translate)."""
    r = plan.radius
    return (
        f'<circle class="ring" r="{_f(1.7 * r)}"/><circle class="bulb" r="{_f(r)}"/>'
        f'<path class="strike" d="M{_f(-r)} {_f(r)}L{_f(r)} {_f(-r)}"/>'
    )


def node_glyph(state: NodeState, plan: Plan, url: str, shapes: str, label: str) -> str:
    node = state.node
    cx, cy = plan.to_svg(node.x, node.y)
    summary = escape(state.summary)  # the title is the link's accessible name too
    seen = node.last_seen_at.isoformat() if node.last_seen_at else ""
    name = label.format(escape(node.name)) if label else ""
    return (
        f'<a class="node {state.classes}" href="{escape(url)}" data-dev-eui="{node.dev_eui}" data-base-class="node"'
        f' data-last-seen="{seen}"><title data-field="summary">{summary}</title>'
        f'<g transform="translate({_f(cx)} {_f(cy)})">{shapes}{name}</g></a>'
    )


def robot_glyph(poses: Sequence[Pose], plan: Plan) -> str:
    """The robot's recent trail (oldest first) and, at its newest pose, an arrow along its heading."""
    r = plan.radius * 2
    points = " ".join(f"{_f(sx)},{_f(sy)}" for sx, sy in (plan.to_svg(p.x, p.y) for p in poses))
    trail = f'<polyline class="trail" points="{points}" stroke-width="{_f(r / 4)}"/>'
    if not poses:
        return f'<g class="robot" hidden>{trail}<path class="pose"/><title data-field="robot">robot</title></g>'
    last = poses[-1]
    title = escape(f"Robot at x={last.x:.2f} m, y={last.y:.2f} m, heading {math.degrees(last.yaw):.0f}°")
    return f'<g class="robot">{trail}{pose_path(last, plan, r)}<title data-field="robot">{title}</title></g>'


def pose_path(pose: Pose, plan: Plan, r: float) -> str:
    cx, cy = plan.to_svg(pose.x, pose.y)
    # The arrow's tip along the heading; y flips, so the SVG angle is the yaw's negative.
    tip = (cx + 1.6 * r * math.cos(-pose.yaw), cy + 1.6 * r * math.sin(-pose.yaw))
    left = (cx + r * math.cos(-pose.yaw + 2.5), cy + r * math.sin(-pose.yaw + 2.5))
    right = (cx + r * math.cos(-pose.yaw - 2.5), cy + r * math.sin(-pose.yaw - 2.5))
    corners = "L".join(f"{_f(x)} {_f(y)}" for x, y in (tip, left, right))
    return f'<path class="pose" d="M{corners}Z"/>'


def room_map(slug: str, states: Sequence[NodeState], poses: Sequence[Pose]) -> SafeString:
    """The plan of the placed nodes and the robot, as one SVG element."""
    placed = [s for s in states if s.node.x is not None and s.node.y is not None]
    plan = Plan.around([(s.node.x, s.node.y) for s in placed] + [(p.x, p.y) for p in poses])
    base = reverse("portal:node", kwargs={"slug": slug, "dev_eui": "0" * 16}).removesuffix("0" * 16 + "/")
    shapes = glyph_shapes(plan)
    r = plan.radius
    label = (
        f'<text class="label" y="{_f(2.6 * r)}" font-size="{_f(1.6 * r)}">{{}}</text>'
        if len(placed) <= LABELS_UP_TO
        else ""
    )
    glyphs = "".join(node_glyph(s, plan, f"{base}{s.node.dev_eui}/", shapes, label) for s in placed)
    view = f"0 0 {_f(plan.width)} {_f(plan.height)}"
    return mark_safe(
        f'<svg class="room-map" viewBox="{view}" role="group" aria-label="Ceiling plan: {len(placed)} node(s)"'
        f' data-x0="{_f(plan.x0)}" data-y1="{_f(plan.y1)}" data-radius="{_f(plan.radius)}"'
        f' preserveAspectRatio="xMidYMid meet">'
        f'<rect class="floor" x="0" y="0" width="{_f(plan.width)}" height="{_f(plan.height)}"/>'
        f"{glyphs}{robot_glyph(poses, plan)}</svg>"
    )
