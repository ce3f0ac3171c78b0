"""Detection bench: ours (``blob``) against the thesis's pipeline (``cht``) on fresh
synthetic frames of the presets; prints its figures as JSON.

    .venv/bin/python bench/detection_bench.py [--quick] [--frames N] [--seed S] [--phone-frames N]

Frames are rendered in memory from a seed that is printed (by default a new one
every run, never one of the seeds the detectors were tuned on: 1–13), encoded, and
decoded as their files would be (to gray, as the platform decodes them), then run
through the whole pipeline (detect, fingerprint, identify, localise) with OpenCV on
one thread. Accuracy, and the speed ratio, come from a pass with the detectors
interleaved frame by frame (so both see the same machine load), each run three
times a frame and the fastest timed, as timeit does against the machine's noise.

Repeats flatter, though: a run finds the frame, and the path it took through the
code, in the CPU's caches and branch predictors, so the fastest of three is a
third to half faster than a frame's first run. Our detector's speed targets are
therefore also checked on the *worker* pass: every frame decoded and run once,
frame after frame, ours alone, as a Celery worker meets captures. (A first run in
the interleaved pass follows the thesis's pipeline on the frame before, which a
worker never runs: it is printed, not checked.) The thesis's figures (Table 6.2:
recall 98.2 %, precision 96.6 %, F1 0.974, 18.4 ms a frame) are printed beside ours
with the targets of issue 5.

Identification is also scored on the nodes whose stripes the frame *resolves*
(:func:`detection.evaluation.stripes_resolved`: at least three stripe periods
across the node's rows in the frame, and an exposure short enough to leave the
stripes at least half the light's swing), with the share of those whose frequency
is read within 1 %, each share with its 95 % Wilson interval (a set's few dozen
such nodes pin it down only so far: 40 of 40 is 0.91-1.0). The ``phone`` preset
renders full-resolution 33 MP photographs (7008×4672, 20 µs rows, LEDs at 2–4 kHz);
only ours runs on it (the Hough transform over radii up to 1 400 px would take
minutes a frame).

With ``VLP_REAL_FRAMES`` naming a folder of the real phone photographs
(``detection/tools/fetch_real_frames.py``: Luxapose's Lumia 1020 samples of its five-LED
rig, 33 MP, 21.035 µs rows), a ``real_frames`` section scores them against their
hand-written truth (``detection/tests/real_frames.json``): LEDs found of 17, false
detections, frequencies within 2 %, named right by the known lights, ms a frame
(pipeline and detector alone, fastest of the repeats and first run), the pose of the
frame taken at a known spot. These four frames are the only real ones there are, and
every one was looked at while the photograph detector was built: the figures are of a
development set, not a held-out one. ``--presets ''`` runs them alone.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import statistics
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from detection.detectors.base import LazyGray  # noqa: E402
from detection.evaluation import evaluate, frame_inputs  # noqa: E402
from detection.imageio import decode_image, load_image  # noqa: E402
from detection.pipeline import detector_named, process_frame  # noqa: E402
from detection.progress import ProgressBar  # noqa: E402
from detection.render.dataset import frame_record, frame_specs, render_spec  # noqa: E402
from detection.tests.real_frames import camera_of, frames_dir, rig_nodes, score, truth  # noqa: E402

THESIS = {"recall": 0.982, "precision": 0.966, "f1": 0.974, "ms_per_frame": 18.4}
TUNED_SEEDS = set(range(1, 14))
TARGET_RECALL = 0.995
TARGET_PRECISION = 0.990
TARGET_RESOLVED_ACCURACY = 0.98
TARGET_WRONG_SHARE = 0.005
# "Frequency estimate within 1 % where >= 3 periods are visible": read, as the naming
# target, on the nodes whose frame resolves their stripes (>= 3 periods, sharp enough).
TARGET_FREQ_WITHIN_1PCT = 0.98
TARGET_MS = {"640x480": 0.5, "1280x720": 1.5, "7008x4672": 100.0}
TARGET_SPEEDUP = 3.0
# The real frames (issue "Detection in the real world"): every LED, nothing else, and
# frequencies within 2 % at least as often as Luxapose's own pipeline (14 of 17), in
# at most 50 ms a 33 MP frame.
REAL_LUXAPOSE = {"leds_found": 17, "false_detections": 0, "frequency_within_2pct": 14, "s_per_frame": "0.2-0.9"}
REAL_TARGET_MS = 50.0
# Frames a preset. A hard frame resolves the stripes of about one node in nine, and
# the shares of those nodes are targets near 98 %: 400 frames gave some 45 such
# nodes, where one miss costs two points and a set read right 99 times in 100
# failed the check about half the time. 1 600 give some 180 (95 % interval ±2 %).
FRAMES = 1600
RENDER_AHEAD = 50  # frames rendered before they are run


def fresh_seed() -> int:
    seed = int.from_bytes(os.urandom(4), "big") % 1_000_000 + 1000
    return seed if seed not in TUNED_SEEDS else seed + 1000


def run_preset(preset: str, seed: int, frames: int, detectors: list[str], repeats: int) -> dict:
    worker: dict[str, list[float]] = {}  # our single runs by frame size, frame after frame
    ours = detector_named("blob") if "blob" in detectors else None

    def worker_pass(encoded: list[tuple[int, bytes, dict]]) -> None:
        for i, data, record in encoded:
            camera, nodes = frame_inputs(record)
            result = process_frame(decode_image(data, f"{preset}-{i}", gray=True), camera, nodes, ours)
            worker.setdefault(f"{result.width}x{result.height}", []).append(result.elapsed_ms)

    rendered = rendered_frames(preset, seed, frames, worker_pass if ours else None)
    scores = evaluate(rendered, detectors, ProgressBar(frames, f"{preset:>6}"), repeats)
    summaries = {name: s.summary() for name, s in scores.items()}
    if ours:
        summaries["blob"]["ms_per_frame_median_worker_by_size"] = {
            size: round(statistics.median(times), 3) for size, times in sorted(worker.items())
        }
    return summaries


def rendered_frames(
    preset: str, seed: int, frames: int, after_batch: Callable[[list], None] | None = None
) -> Iterator[tuple[str, np.ndarray, dict]]:
    """The preset's frames, rendered and encoded RENDER_AHEAD at a time, each then
    decoded just before the pipeline runs on it, as a worker decodes a capture (a
    renderer churning the caches in between would slow every first run); then
    ``after_batch`` gets the batch's (index, encoded bytes, record)."""
    specs = iter(enumerate(frame_specs(preset, seed, frames)))
    while batch := list(itertools.islice(specs, RENDER_AHEAD)):
        encoded = []
        for i, (spec, rng) in batch:
            rendered = render_spec(spec, rng)
            encoded.append((i, rendered.encoded, frame_record(spec, rendered, f"{i:06d}{rendered.extension}")))
        for i, data, record in encoded:
            yield f"{preset}-{seed}-{i}", decode_image(data, f"{preset}-{i}", gray=True), record
        if after_batch:
            after_batch(encoded)


def speed_ratios(results: dict) -> dict:
    """How many times longer the thesis's pipeline takes than ours, per preset and size."""
    out = {}
    for preset, by_detector in results.items():
        ours, ref = by_detector.get("blob"), by_detector.get("cht")
        if ours is None or ref is None:
            continue
        entry = {"all": round(ref["ms_per_frame_median"] / ours["ms_per_frame_median"], 2)}
        for size, ms in ours["ms_per_frame_median_by_size"].items():
            other = ref["ms_per_frame_median_by_size"].get(size)
            if other and ms:
                entry[size] = round(other / ms, 2)
        out[preset] = entry
    return out


def verdicts(results: dict) -> dict:
    """Issue 5's targets, checked on every preset."""
    out = {}
    for preset, by_detector in results.items():
        ours, ref = by_detector.get("blob"), by_detector.get("cht")
        if ours is None:
            continue
        ident = ours["identification"]
        resolved = ident["resolvable"]
        checks = {
            "recall >= 99.5 %": ours["recall"] >= TARGET_RECALL,
            "precision >= 99.0 %": ours["precision"] >= TARGET_PRECISION,
            "beats thesis recall": ours["recall"] > THESIS["recall"],
            "beats thesis precision": ours["precision"] > THESIS["precision"],
            "beats thesis F1": ours["f1"] > THESIS["f1"],
            "resolvable nodes named >= 98 %": resolved["accuracy"] is None
            or resolved["accuracy"] >= TARGET_RESOLVED_ACCURACY,
            "frequency within 1 % on resolvable nodes >= 98 %": resolved["frequency_within_1pct"] is None
            or resolved["frequency_within_1pct"] >= TARGET_FREQ_WITHIN_1PCT,
            "wrong names <= 0.5 % of detections": (ident["wrong_share_of_detections"] or 0.0) <= TARGET_WRONG_SHARE,
        }
        loc = ours["localisation"]
        if loc["position_error_m_median"] is not None:
            checks["position median <= 1 cm"] = loc["position_error_m_median"] <= 0.01
            checks["position p95 <= 3 cm"] = loc["position_error_m_p95"] <= 0.03
        for size, ms in ours["ms_per_frame_median_by_size"].items():
            if size in TARGET_MS:
                checks[f"{size} median <= {TARGET_MS[size]:g} ms"] = ms <= TARGET_MS[size]
        for size, ms in ours.get("ms_per_frame_median_worker_by_size", {}).items():
            if size in TARGET_MS:
                checks[f"{size} worker median (single runs) <= {TARGET_MS[size]:g} ms"] = ms <= TARGET_MS[size]
        if ref is not None:
            checks["faster than cht"] = ours["ms_per_frame_median"] < ref["ms_per_frame_median"]
            checks[f">= {TARGET_SPEEDUP:g}x faster than cht"] = (
                ref["ms_per_frame_median"] >= TARGET_SPEEDUP * ours["ms_per_frame_median"]
            )
        out[preset] = checks
    return out


def real_frames_section(folder: Path, repeats: int) -> dict:
    """The real photographs against their truth (see the module's docstring)."""
    frames, totals = [], {"leds": 0, "found": 0, "false": 0, "within_2pct": 0, "named_right": 0, "named_wrong": 0}
    totals["named_right_after_pose"] = 0
    pose_report = None
    ours = detector_named("blob")
    for frame in truth()["frames"]:
        image = load_image(folder / frame["name"], gray=True)
        camera, nodes = camera_of(frame), rig_nodes()
        runs = [process_frame(image, camera, nodes, ours) for _ in range(max(1, repeats))]
        result = runs[-1]
        detect_ms = []
        for _ in range(max(1, repeats)):
            start = time.perf_counter()
            ours.detect(LazyGray(image), frame["readout_axis"])
            detect_ms.append((time.perf_counter() - start) * 1000.0)
        s = score(frame, result.detections)
        after_pose = sum(1 for d in result.detections if d.node and any(
            d.node == f"led-{led['frequency_hz']}" and math.hypot(d.cx - led["center"][0], d.cy - led["center"][1])
            <= led["radius"] for led in frame["leds"]))  # fmt: skip
        entry = {
            "frame": frame["name"],
            "readout_axis": frame["readout_axis"],
            "leds": s.leds,
            "found": s.found,
            "false_detections": s.false,
            "frequency_within_2pct": s.within,
            "frequency_error_pct": s.errors_pct,
            "named_right": s.named,
            "named_wrong": s.named_wrong,
            "named_right_after_pose": after_pose,
            "ms_pipeline_first_run": round(runs[0].elapsed_ms, 1),
            "ms_pipeline_fastest": round(min(r.elapsed_ms for r in runs), 1),
            "ms_detector_fastest": round(min(detect_ms), 1),
        }
        if "phone_position_m" in frame and result.pose is not None:
            x, y = frame["phone_position_m"]
            pose = result.pose
            pose_report = {
                "frame": frame["name"],
                "truth_m": [x, y],
                "estimate_m": [round(pose.pose.x, 4), round(pose.pose.y, 4)],
                "error_m": round(math.hypot(pose.pose.x - x, pose.pose.y - y), 4),
                "yaw_rad": round(pose.pose.yaw, 4),
                "residual_px": round(pose.residual_px, 2),
                "inliers": pose.inliers,
                "outliers": pose.outliers,
            }
        frames.append(entry)
        for key, value in (("leds", s.leds), ("found", s.found), ("false", s.false), ("within_2pct", s.within)):
            totals[key] += value
        totals["named_right"] += s.named
        totals["named_wrong"] += s.named_wrong
        totals["named_right_after_pose"] += after_pose
    fastest = [f["ms_pipeline_fastest"] for f in frames]
    detector = [f["ms_detector_fastest"] for f in frames]
    totals["ms_pipeline_median"] = round(statistics.median(fastest), 1)
    totals["ms_pipeline_max"] = max(fastest)
    totals["ms_detector_median"] = round(statistics.median(detector), 1)
    return {
        "note": "development set: all four frames were looked at while the detector was built (not held out)",
        "load_average_1min": round(os.getloadavg()[0], 2),
        "luxapose": REAL_LUXAPOSE,
        "frames": frames,
        "totals": totals,
        "pose": pose_report,
        "targets": {
            "every LED found": totals["found"] == totals["leds"],
            "no false detection": totals["false"] == 0,
            "frequency within 2 % >= Luxapose's 14 of 17": totals["within_2pct"]
            >= REAL_LUXAPOSE["frequency_within_2pct"],
            "every LED named right": totals["named_right"] == totals["leds"] and totals["named_wrong"] == 0,
            f"pipeline <= {REAL_TARGET_MS:g} ms a frame (slowest, fastest of repeats)": totals["ms_pipeline_max"]
            <= REAL_TARGET_MS,
        },
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help=f"60 frames a preset instead of {FRAMES}")
    parser.add_argument("--frames", type=int, default=None, help="frames per preset")
    parser.add_argument("--seed", type=int, default=None, help="default: a fresh one, printed")
    parser.add_argument("--presets", default="thesis,hard,phone")
    parser.add_argument("--phone-frames", type=int, default=3, help="33 MP frames of the phone preset")
    parser.add_argument("--detectors", default="blob,cht")
    parser.add_argument("--repeats", type=int, default=3, help="runs per frame; the fastest is timed")
    args = parser.parse_args(argv)

    cv2.setNumThreads(1)
    seed = args.seed if args.seed is not None else fresh_seed()
    frames = args.frames or (60 if args.quick else FRAMES)
    detectors = [d.strip() for d in args.detectors.split(",") if d.strip()]
    presets = [p.strip() for p in args.presets.split(",") if p.strip()]
    print(f"seed {seed}, {frames} frames per preset", file=sys.stderr)
    started = time.monotonic()
    counts = {p: (args.phone_frames if p == "phone" else frames) for p in presets}
    results = {
        p: run_preset(p, seed + k, counts[p], [d for d in detectors if p != "phone" or d == "blob"], args.repeats)
        for k, p in enumerate(presets)
        if counts[p] > 0
    }
    report = {
        "seed": seed,
        "seeds_by_preset": {p: seed + k for k, p in enumerate(presets)},
        "frames_per_preset": counts,
        "opencv_threads": cv2.getNumThreads(),
        "thesis_table_6_2": THESIS,
        "results": results,
        "speed_ratio_cht_over_blob": speed_ratios(results),
        "targets": verdicts(results),
    }
    folder, why = frames_dir()
    report["real_frames"] = real_frames_section(folder, args.repeats) if folder else {"skipped": why}
    report["bench_seconds"] = round(time.monotonic() - started, 1)
    print(json.dumps(report, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
