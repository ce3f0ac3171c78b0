"""The virtual robot's world: nodes (and fixtures) on a ceiling, from JSON or defaults.

Scene file::

    {"height_m": 1.1, "node_radius_m": 0.06,
     "start": {"x": 0.3, "y": 0.3, "yaw": 0.0},
     "nodes": [{"name": "N1", "x": 0.15, "y": 0.2, "modulation": "pwm",
                "frequency_hz": 1000, "duty_cycle": 0.8}, ...],
     "fixtures": [{"x": 1.0, "y": 0.5, "width_m": 0.6, "length_m": 0.1, "angle": 0.0}]}
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from detection.camera import Pose
from detection.inputs import InputError, _number, parse_nodes
from detection.lights import NodeLight


@dataclass
class Fixture:
    """A ceiling light that is not a node: a steady rectangular panel."""

    x: float
    y: float
    width_m: float
    length_m: float
    angle: float = 0.0


@dataclass
class Scene:
    height_m: float = 1.1
    node_radius_m: float = 0.06
    nodes: list[NodeLight] = field(default_factory=list)
    fixtures: list[Fixture] = field(default_factory=list)
    start: Pose = field(default_factory=lambda: Pose(0.3, 0.3, 0.0))


def default_scene() -> Scene:
    """The thesis testbed: three PWM nodes at 1, 2 and 3 kHz with 80 % duty."""
    nodes = [
        NodeLight("N1", 0.15, 0.20, "pwm", 1000.0, 0.8),
        NodeLight("N2", 0.52, 0.12, "pwm", 2000.0, 0.8),
        NodeLight("N3", 0.36, 0.52, "pwm", 3000.0, 0.8),
    ]
    return Scene(nodes=nodes)


def parse_scene(data: Any, where: str = "scene") -> Scene:
    if not isinstance(data, dict):
        raise InputError(f"{where}: must be a JSON object")
    scene = default_scene()
    if "height_m" in data:
        scene.height_m = _number(where, "height_m", data["height_m"], positive=True)
    if "node_radius_m" in data:
        scene.node_radius_m = _number(where, "node_radius_m", data["node_radius_m"], positive=True)
    if "nodes" in data:
        scene.nodes = parse_nodes(data["nodes"], f"{where}.nodes")
    if "start" in data:
        s = data["start"]
        if not isinstance(s, dict):
            raise InputError(f"{where}.start: must be an object")
        scene.start = Pose(
            _number(f"{where}.start", "x", s.get("x", 0.0)),
            _number(f"{where}.start", "y", s.get("y", 0.0)),
            _number(f"{where}.start", "yaw", s.get("yaw", 0.0)),
        )
    fixtures = []
    for i, f in enumerate(data.get("fixtures", [])):
        at = f"{where}.fixtures[{i}]"
        if not isinstance(f, dict):
            raise InputError(f"{at}: must be an object")
        fixtures.append(
            Fixture(
                _number(at, "x", f.get("x")),
                _number(at, "y", f.get("y")),
                _number(at, "width_m", f.get("width_m"), positive=True),
                _number(at, "length_m", f.get("length_m"), positive=True),
                _number(at, "angle", f.get("angle", 0.0)),
            )
        )
    scene.fixtures = fixtures
    return scene


def load_scene(path: str | Path) -> Scene:
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputError(f"{p}: cannot be read ({exc})") from None
    except json.JSONDecodeError as exc:
        raise InputError(f"{p}: not valid JSON ({exc.msg})") from None
    return parse_scene(data, str(p))
