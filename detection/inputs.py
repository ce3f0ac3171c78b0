"""Validated reading of the ``--camera`` and ``--nodes`` JSON files of ``detect``.

Every problem becomes an :class:`InputError` that names the file and the field, so
a command can print it and exit non-zero instead of showing a traceback.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from detection.camera import READOUT_AXES, Camera
from detection.lights import MODULATIONS, NodeLight

CAMERA_REQUIRED = ("focal_px", "height_m")
CAMERA_OPTIONAL = ("cx", "cy", "row_time_us", "exposure_us", "readout_axis")
NODE_KEYS = ("name", "x", "y", "modulation", "frequency_hz", "duty_cycle")
MAX_JSON_BYTES = 4 * 1024 * 1024


class InputError(ValueError):
    """A bad input file or value, with a message fit for the user."""


def read_json(path: str | Path) -> Any:
    """Parse a JSON file, or raise InputError naming it."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"{p}: no such file")
    try:
        if p.stat().st_size > MAX_JSON_BYTES:
            raise InputError(f"{p}: larger than {MAX_JSON_BYTES} bytes")
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{p}: cannot be read ({exc})") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"{p}: not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})") from None


def _number(where: str, key: str, value: Any, positive: bool = False, allow_none: bool = False) -> float | None:
    if value is None and allow_none:
        return None
    # bool is an int in Python; a JSON true is not a number here.
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"{where}: {key!r} must be a number, got {type(value).__name__}")
    if not math.isfinite(value):
        raise InputError(f"{where}: {key!r} must be finite")
    if positive and value <= 0:
        raise InputError(f"{where}: {key!r} must be positive, got {value}")
    return float(value)


def parse_camera(data: Any, where: str = "camera") -> Camera:
    """A :class:`Camera` from ``{"focal_px", "height_m", ["cx", "cy", "row_time_us", "exposure_us",
    "readout_axis"]}``.

    ``cx``/``cy`` default to the frame centre; without ``row_time_us`` there are no
    fingerprints; ``readout_axis`` is ``"y"`` (sensor rows are image rows, the default)
    or ``"x"`` (they are image columns: a portrait phone photograph).
    """
    if not isinstance(data, dict):
        raise InputError(f"{where}: must be a JSON object, got {type(data).__name__}")
    unknown = sorted(set(data) - set(CAMERA_REQUIRED) - set(CAMERA_OPTIONAL))
    if unknown:
        allowed = ", ".join(CAMERA_REQUIRED + CAMERA_OPTIONAL)
        raise InputError(f"{where}: unknown key {unknown[0]!r} (allowed: {allowed})")
    for key in CAMERA_REQUIRED:
        if key not in data:
            raise InputError(f"{where}: missing key {key!r}")
    axis = data.get("readout_axis", "y")
    if axis not in READOUT_AXES:
        raise InputError(f"{where}: 'readout_axis' must be one of {', '.join(map(repr, READOUT_AXES))}, got {axis!r}")
    return Camera(
        focal_px=_number(where, "focal_px", data["focal_px"], positive=True),
        height_m=_number(where, "height_m", data["height_m"], positive=True),
        cx=_number(where, "cx", data.get("cx"), allow_none=True),
        cy=_number(where, "cy", data.get("cy"), allow_none=True),
        row_time_us=_number(where, "row_time_us", data.get("row_time_us"), positive=True, allow_none=True),
        exposure_us=_number(where, "exposure_us", data.get("exposure_us"), positive=True, allow_none=True),
        readout_axis=axis,
    )


def parse_nodes(data: Any, where: str = "nodes") -> list[NodeLight]:
    """Nodes from ``[{"name", "x", "y", "modulation", "frequency_hz", "duty_cycle"}, ...]``."""
    if not isinstance(data, list):
        raise InputError(f"{where}: must be a JSON list of nodes, got {type(data).__name__}")
    nodes: list[NodeLight] = []
    seen: set[str] = set()
    for i, item in enumerate(data):
        at = f"{where}[{i}]"
        if not isinstance(item, dict):
            raise InputError(f"{at}: must be an object, got {type(item).__name__}")
        for key in NODE_KEYS:
            if key not in item:
                raise InputError(f"{at}: missing key {key!r}")
        name = item["name"]
        if not isinstance(name, str) or not name:
            raise InputError(f"{at}: 'name' must be a non-empty string")
        if name in seen:
            raise InputError(f"{at}: duplicate node name {name!r}")
        seen.add(name)
        modulation = item["modulation"]
        if modulation not in MODULATIONS:
            raise InputError(f"{at}: 'modulation' must be one of {', '.join(MODULATIONS)}, got {modulation!r}")
        duty = _number(at, "duty_cycle", item["duty_cycle"])
        if not 0.0 <= duty <= 1.0:
            raise InputError(f"{at}: 'duty_cycle' must be a fraction 0–1, got {duty}")
        nodes.append(
            NodeLight(
                name=name,
                x=_number(at, "x", item["x"]),
                y=_number(at, "y", item["y"]),
                modulation=modulation,
                frequency_hz=_number(at, "frequency_hz", item["frequency_hz"], positive=True),
                duty_cycle=duty,
            )
        )
    return nodes


def load_camera(path: str | Path) -> Camera:
    return parse_camera(read_json(path), str(path))


def load_nodes(path: str | Path) -> list[NodeLight]:
    return parse_nodes(read_json(path), str(path))
