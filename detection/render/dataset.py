"""Synthetic datasets on disk: frames plus a ``manifest.json`` of ground truth.

Layout::

    DIR/manifest.json        {"format": 1, "preset", "seed", "frames": [FRAME, ...]}
    DIR/frames/000000.jpg    (or .png)

and each FRAME is ``{"image", "width", "height", "camera", "pose", "nodes",
"objects", "distractors", "meta"}``: ``camera`` holds the keys of the ``detect``
``--camera`` file plus ``exposure_us``; ``nodes`` the ``--nodes`` file (the applied
lights); ``objects`` one entry a node with its box (``[x, y, w, h]``, clipped to the
frame), circle, visibility, ``ignore`` flag and true fingerprint.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from detection.camera import Camera, Pose
from detection.lights import NodeLight
from detection.render.frame import RenderedFrame, render_frame
from detection.render.presets import FrameSpec, sample_frame

MANIFEST = "manifest.json"
FORMAT = 1


def frame_specs(preset: str, seed: int, count: int) -> Iterator[tuple[FrameSpec, np.random.Generator]]:
    """``count`` frame specs of ``preset``; frame i depends only on (seed, i)."""
    for child in np.random.SeedSequence(seed).spawn(count):
        rng = np.random.default_rng(child)
        yield sample_frame(preset, rng), rng


def render_spec(spec: FrameSpec, rng: np.random.Generator) -> RenderedFrame:
    """Render a sampled frame."""
    return render_frame(spec.sources, spec.pose, spec.exposure, spec.optics, rng)


def frame_record(spec: FrameSpec, frame: RenderedFrame, image: str) -> dict:
    """The manifest entry of one rendered frame."""
    cam = spec.exposure.camera
    return {
        "image": image,
        "width": spec.exposure.width,
        "height": spec.exposure.height,
        "camera": {k: (round(v, 4) if isinstance(v, float) else v) for k, v in cam.to_dict().items()},
        "pose": spec.pose.to_dict(),
        "nodes": [n.to_dict() for n in spec.nodes],
        "objects": frame.objects,
        "distractors": frame.distractors,
        "meta": spec.meta,
    }


def write_dataset(
    directory: str | Path,
    frames: int,
    seed: int,
    preset: str = "thesis",
    progress: Callable[[int, int], None] | None = None,
) -> Path:
    """Render ``frames`` frames of ``preset`` from ``seed`` into ``directory``."""
    if frames < 1:
        raise ValueError("frames must be at least 1")
    root = Path(directory)
    (root / "frames").mkdir(parents=True, exist_ok=True)
    records = []
    for i, (spec, rng) in enumerate(frame_specs(preset, seed, frames)):
        frame = render_spec(spec, rng)
        name = f"frames/{i:06d}{frame.extension}"
        (root / name).write_bytes(frame.encoded)
        records.append(frame_record(spec, frame, name))
        if progress:
            progress(i + 1, frames)
    manifest = {"format": FORMAT, "preset": preset, "seed": seed, "frames": records}
    path = root / MANIFEST
    path.write_text(json.dumps(manifest, indent=1))
    return path


@dataclass
class DatasetFrame:
    """One frame of a dataset as the evaluation reads it."""

    path: Path
    record: dict

    @property
    def camera(self) -> Camera:
        return Camera(**self.record["camera"])

    @property
    def pose(self) -> Pose:
        return Pose(**self.record["pose"])

    @property
    def nodes(self) -> list[NodeLight]:
        return [NodeLight(**n) for n in self.record["nodes"]]


def load_dataset(directory: str | Path) -> tuple[dict, list[DatasetFrame]]:
    """The manifest and frames of a dataset written by :func:`write_dataset`."""
    root = Path(directory)
    path = root / MANIFEST
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no dataset manifest (render one with render_dataset)")
    try:
        manifest = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not valid JSON ({exc})") from exc
    if manifest.get("format") != FORMAT or not isinstance(manifest.get("frames"), list):
        raise ValueError(f"{path}: not a dataset manifest of format {FORMAT}")
    return manifest, [DatasetFrame(root / r["image"], r) for r in manifest["frames"]]
