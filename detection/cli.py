"""What the management commands do, as plain functions (no Django, no database).

Each raises :class:`detection.inputs.InputError` for bad input; the commands turn
that into ``CommandError``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import TextIO

from detection.detectors import available, get_detector
from detection.evaluation import evaluate
from detection.imageio import ImageError, load_image
from detection.inputs import InputError, load_camera, load_nodes
from detection.pipeline import FrameResult, process_frame
from detection.progress import ProgressBar
from detection.render import PRESETS, load_dataset, write_dataset
from detection.report import write_report


def check_detector(name: str | None) -> str | None:
    """The name if registered; InputError listing the choices otherwise."""
    if name is not None and name not in available():
        raise InputError(f"unknown detector {name!r}; choose one of {', '.join(available())}")
    return name


def describe(path: str, result: FrameResult) -> str:
    """One human-readable line about a processed frame."""
    names = [d.node for d in result.detections if d.node]
    line = f"{path}: {result.width}×{result.height}, {len(result.detections)} node(s)"
    if names:
        line += " (" + ", ".join(names) + ")"
    if result.pose:
        p = result.pose
        line += (
            f", pose x={p.pose.x:.3f} m y={p.pose.y:.3f} m yaw={math.degrees(p.pose.yaw):.1f}° ±{p.residual_px:.1f} px"
        )
    return line + f", {result.elapsed_ms:.1f} ms"


def detect_images(
    images: Sequence[str],
    out: TextIO,
    detector: str | None = None,
    camera_path: str | None = None,
    nodes_path: str | None = None,
    as_json: bool = False,
) -> list[str]:
    """Run the pipeline on each image and print one line per image.

    Bad ``--camera``/``--nodes`` files or an unknown detector raise InputError before
    any image is read; a bad image is reported and skipped. Returns the messages of
    the images that failed.
    """
    if not images:
        raise InputError("no image given")
    check_detector(detector)
    camera = load_camera(camera_path) if camera_path else None
    nodes = load_nodes(nodes_path) if nodes_path else None
    det = get_detector(detector)
    failures: list[str] = []
    for path in images:
        try:
            image = load_image(path, gray=True)  # the pipeline reads gray levels only
        except ImageError as exc:
            failures.append(str(exc))
            continue
        result = process_frame(image, camera, nodes, det)
        if as_json:
            out.write(json.dumps(result.to_dict(str(path))) + "\n")
        else:
            out.write(describe(str(path), result) + "\n")
        out.flush()
    return failures


def render(directory: str, frames: int, seed: int, preset: str, stream: TextIO | None = None) -> Path:
    """Render a dataset with a progress bar; returns the manifest's path."""
    if preset not in PRESETS:
        raise InputError(f"unknown preset {preset!r}; choose one of {', '.join(PRESETS)}")
    if frames < 1:
        raise InputError("--frames must be at least 1")
    bar = ProgressBar(frames, f"render {preset}", stream)
    return write_dataset(directory, frames, seed, preset, progress=bar)


def evaluate_directory(
    directory: str,
    detectors: Sequence[str] | None = None,
    report_path: str | None = None,
    stream: TextIO | None = None,
    repeats: int = 1,
) -> tuple[dict, Path]:
    """Evaluate detectors on a dataset (each frame run ``repeats`` times, the fastest
    timed: :func:`~detection.evaluation.evaluate`); returns the summaries and the
    report's path."""
    names = list(detectors or available())
    for name in names:
        check_detector(name)
    try:
        manifest, frames = load_dataset(directory)
    except (FileNotFoundError, ValueError) as exc:
        raise InputError(str(exc)) from None
    by_id = {str(f.path): f for f in frames}

    def inputs():
        for f in frames:
            try:
                yield str(f.path), load_image(f.path, gray=True), f.record
            except ImageError as exc:
                raise InputError(str(exc)) from None

    bar = ProgressBar(len(frames), "evaluate", stream)
    scores = evaluate(inputs(), names, progress=bar, repeats=repeats)
    report = Path(report_path) if report_path else Path(directory) / "report.html"
    write_report(
        report,
        scores,
        lambda frame_id: load_image(by_id[frame_id].path),
        title=f"Detection evaluation — {manifest.get('preset')} seed {manifest.get('seed')}",
    )
    return {name: s.summary() for name, s in scores.items()}, report
