"""The real phone photographs of Luxapose's test rig and their hand-written truth
(``real_frames.json``), for the tests and the bench: where the frames are, the camera
and nodes of each, and how a frame's detections score against its LEDs.

The frames are fetched, never committed (``detection/tools/fetch_real_frames.py``), into
the folder ``$VLP_REAL_FRAMES`` names; without it the tests that need them skip.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

from detection.camera import Camera
from detection.detectors.base import Detection
from detection.lights import NodeLight

TRUTH_FILE = Path(__file__).with_name("real_frames.json")
ENV = "VLP_REAL_FRAMES"
FREQUENCY_WITHIN = 0.02  # the figure: a frequency read within 2 %


def truth() -> dict:
    return json.loads(TRUTH_FILE.read_text(encoding="utf-8"))


def frames_dir() -> tuple[Path | None, str]:
    """The folder of fetched frames, or None and why not."""
    where = os.environ.get(ENV)
    if not where:
        return None, f"{ENV} is not set (fetch the frames with detection/tools/fetch_real_frames.py)"
    folder = Path(where)
    missing = [f["name"] for f in truth()["frames"] if not (folder / f["name"]).is_file()]
    if missing:
        return None, f"{folder} lacks {', '.join(missing)} (run detection/tools/fetch_real_frames.py)"
    return folder, ""


def camera_of(frame: dict) -> Camera:
    cam = truth()["camera"]
    return Camera(
        focal_px=cam["focal_px"],
        row_time_us=cam["row_time_us"],
        height_m=cam["height_m"],
        readout_axis=frame["readout_axis"],
    )


def rig_nodes() -> list[NodeLight]:
    """The rig's five LEDs as the testbed's known lights (named by their frequency)."""
    return [NodeLight(f"led-{hz}", x, y, "pwm", float(hz), 0.5) for hz, (x, y) in sorted(truth()["rig_in_m"].items())]


@dataclass
class FrameScore:
    """A frame's detections against its LEDs: one-to-one, nearest centre within the LED's radius."""

    leds: int = 0
    found: int = 0
    false: int = 0
    within: int = 0  # frequency read within FREQUENCY_WITHIN
    named: int = 0  # named the right LED by the known lights (before the pose's vote)
    named_wrong: int = 0
    errors_pct: list[float | None] = field(default_factory=list)


def score(frame: dict, detections: list[Detection]) -> FrameScore:
    out = FrameScore(leds=len(frame["leds"]))
    free = list(detections)
    for led in frame["leds"]:
        (lx, ly), r = led["center"], led["radius"]
        near = [d for d in free if math.hypot(d.cx - lx, d.cy - ly) <= r]
        if not near:
            out.errors_pct.append(None)
            continue
        d = min(near, key=lambda d: math.hypot(d.cx - lx, d.cy - ly))
        free.remove(d)
        out.found += 1
        if d.fingerprint is not None:
            err = float(d.fingerprint.frequency_hz) / led["frequency_hz"] - 1.0
            out.errors_pct.append(round(100 * err, 2))
            out.within += int(abs(err) <= FREQUENCY_WITHIN)
        else:
            out.errors_pct.append(None)
        name = d.node or d.extra.get("rejected_node")
        if name == f"led-{led['frequency_hz']}":
            out.named += 1
        elif name is not None:
            out.named_wrong += 1
    out.false = len(free)
    return out
