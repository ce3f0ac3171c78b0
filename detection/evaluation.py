"""Score detectors on frames with ground truth.

Detection: a detection and a ground-truth node match at IoU ≥ 0.5 of their
clipped boxes (greedy by score, each used once). Ground truth flagged ``ignore``
(almost all outside the frame, or dark in every row it covers) counts neither as
a miss nor, when found, as a false alarm. Identification is judged on the
matched detections: correct, wrong or unknown. Localisation compares the pose
with the frame's true pose.

A node's stripes are *resolved* by a frame (:func:`stripes_resolved`) when the
rows of it inside the frame span at least ``RESOLVE_MIN_PERIODS`` stripe periods
and the exposure leaves the stripes at least ``RESOLVE_MIN_CONTRAST`` of the
light's own swing (a row averages the light over the exposure: a PWM pulse
shorter than the exposure never reaches its on level, a sine loses
``|sinc(f·exposure)|``; of a saturated node's stripes only what stays below full
scale and is not filled by blooming is left; the renderer records this as
``stripe_contrast``, the swing that ``RESOLVE_MIN_PERIODS`` of its periods keep, so
that one dip left at a bloomed disk's edge is not taken for a resolved pattern).
Only these nodes can be asked to be named from their stripes; identification and
frequency accuracy are reported on them separately.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

import numpy as np

from detection.camera import Camera, Pose, wrap_angle
from detection.detectors.base import Detection
from detection.lights import NodeLight
from detection.pipeline import FrameResult, detector_named, process_frame
from detection.render.physics import Waveform, row_means

IOU_MATCH = 0.5
RESOLVE_MIN_PERIODS = 3.0
RESOLVE_MIN_CONTRAST = 0.5
FULL_SCALE_DN = 255.0
FREQ_TOLERANCE = 0.01  # a frequency estimate "within 1 %"


@dataclass(frozen=True)
class Resolution:
    """What a frame shows of a node's stripes."""

    periods: float  # stripe periods across the node's rows inside the frame
    contrast: float  # stripe swing left by the exposure, share of the light's swing
    resolved: bool


def stripe_contrast(
    modulation: str, frequency_hz: float, duty: float, exposure_us: float, on_level_dn: float | None = None
) -> float:
    """Peak-to-peak of the row means over one period, relative to the light's swing;
    with ``on_level_dn`` (the node's signal fully on) both are clipped at the 8-bit
    full scale first, so a saturated node whose dips stay above it shows none."""
    if frequency_hz <= 0:
        return 0.0
    if not exposure_us or exposure_us <= 0:
        return 1.0
    wave = (
        Waveform(modulation, frequency_hz, duty, 0.5, 0.5)
        if modulation == "sin"
        else Waveform("pwm", frequency_hz, duty)
    )
    steps = 256
    rows = np.arange(steps)
    means = row_means(wave, rows, 0.0, 1e6 / (frequency_hz * steps), exposure_us)
    swing = 1.0 if wave.kind == "pwm" else 2.0 * wave.amplitude
    if on_level_dn:
        full = min(FULL_SCALE_DN, on_level_dn)
        lo = min(FULL_SCALE_DN, on_level_dn * float(means.min()))
        hi = min(FULL_SCALE_DN, on_level_dn * float(means.max()))
        floor = on_level_dn * (1.0 - swing) if wave.kind == "sin" else 0.0
        return float((hi - lo) / max(full - min(full, floor), 1e-9))
    return float((means.max() - means.min()) / swing)


def stripes_resolved(obj: dict, camera: dict | None, frame_height: int | None) -> Resolution | None:
    """Whether a ground-truth node's stripes are resolved by its frame (see module doc);
    None when the record lacks what it takes to say."""
    fp = obj.get("fingerprint") or {}
    if not camera or not camera.get("row_time_us") or not fp.get("frequency_hz") or "center" not in obj:
        return None
    f = float(fp["frequency_hz"])
    cy, r = float(obj["center"][1]), float(obj.get("radius", 0.0))
    height = float(frame_height) if frame_height else cy + r
    rows = max(0.0, min(height, cy + r) - max(0.0, cy - r))
    periods = rows * f * float(camera["row_time_us"]) * 1e-6
    # The renderer records what the sensor kept of the stripes (blooming included);
    # without it, the exposure blur and clipping alone are computed here.
    contrast = (
        obj["stripe_contrast"]
        if "stripe_contrast" in obj
        else stripe_contrast(
            fp.get("modulation", "pwm"),
            f,
            float(fp.get("duty_cycle", 0.5)),
            float(camera.get("exposure_us") or 0.0),
            obj.get("on_level_dn"),
        )
    )
    return Resolution(periods, contrast, periods >= RESOLVE_MIN_PERIODS and contrast >= RESOLVE_MIN_CONTRAST)


def box_iou(a, b) -> float:
    """IoU of two ``[x, y, w, h]`` boxes."""
    ix = max(0.0, min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1]))
    inter = ix * iy
    union = a[2] * a[3] + b[2] * b[3] - inter
    return inter / union if union > 0 else 0.0


@dataclass
class FrameMatch:
    """How one frame's detections met its ground truth."""

    tp: list[tuple[Detection, dict]] = field(default_factory=list)
    fp: list[Detection] = field(default_factory=list)
    fn: list[dict] = field(default_factory=list)
    ignored: int = 0


def _covered(det_box, ignore_box) -> bool:
    """A detection on an ignored node: overlapping it well, or lying mostly inside it."""
    ix = max(0.0, min(det_box[0] + det_box[2], ignore_box[0] + ignore_box[2]) - max(det_box[0], ignore_box[0]))
    iy = max(0.0, min(det_box[1] + det_box[3], ignore_box[1] + ignore_box[3]) - max(det_box[1], ignore_box[1]))
    area = det_box[2] * det_box[3]
    return box_iou(det_box, ignore_box) >= IOU_MATCH or (area > 0 and ix * iy / area >= 0.5)


def match_frame(detections: list[Detection], objects: list[dict]) -> FrameMatch:
    """Greedy IoU ≥ 0.5 matching of detections (by score) to ground-truth nodes.

    Detections left over that sit on an ``ignore`` node are neither right nor wrong.
    """
    truth = [o for o in objects if o.get("bbox") and not o.get("ignore")]
    ignored = [o for o in objects if o.get("bbox") and o.get("ignore")]
    used = [False] * len(truth)
    out = FrameMatch()
    for d in sorted(detections, key=lambda d: -d.score):
        best, best_iou = -1, IOU_MATCH
        for k, o in enumerate(truth):
            if used[k]:
                continue
            iou = box_iou(d.bbox, o["bbox"])
            if iou >= best_iou:
                best, best_iou = k, iou
        if best >= 0:
            used[best] = True
            out.tp.append((d, truth[best]))
        elif any(_covered(d.bbox, o["bbox"]) for o in ignored):
            out.ignored += 1
        else:
            out.fp.append(d)
    out.fn = [o for k, o in enumerate(truth) if not used[k]]
    return out


@dataclass
class DetectorScore:
    """Running totals for one detector."""

    name: str
    tp: int = 0
    fp: int = 0
    fn: int = 0
    ignored: int = 0
    id_correct: int = 0
    id_wrong: int = 0
    id_unknown: int = 0
    id_on_false_alarms: int = 0
    resolvable: int = 0  # matched nodes whose stripes the frame resolves
    res_correct: int = 0
    res_wrong: int = 0
    res_unknown: int = 0
    res_freq_ok: int = 0  # resolvable nodes read within FREQ_TOLERANCE
    periods3: int = 0  # matched nodes with at least three periods in view, any exposure
    periods3_freq_ok: int = 0
    fp_known: int = 0
    freq_errors: list[float] = field(default_factory=list)
    duty_errors: list[float] = field(default_factory=list)
    modulation_right: int = 0
    frames: int = 0
    frames_with_pose: int = 0
    frames_localisable: int = 0  # frames with at least two visible nodes
    pos_errors: list[float] = field(default_factory=list)
    yaw_errors: list[float] = field(default_factory=list)
    times_ms: list[float] = field(default_factory=list)
    times_by_size: dict[str, list[float]] = field(default_factory=dict)
    first_times_by_size: dict[str, list[float]] = field(default_factory=dict)  # a frame's first run alone
    failures: list[dict] = field(default_factory=list)

    def add(self, result: FrameResult, record: dict, frame_id: str, first_run_ms: float | None = None) -> None:
        """Score one frame's result; ``first_run_ms``: the time of its first run, when
        ``result`` is the fastest of several."""
        match = match_frame(result.detections, record["objects"])
        self.frames += 1
        self.tp += len(match.tp)
        self.fp += len(match.fp)
        self.fn += len(match.fn)
        self.ignored += match.ignored
        self.times_ms.append(result.elapsed_ms)
        size = f"{result.width}x{result.height}"
        self.times_by_size.setdefault(size, []).append(result.elapsed_ms)
        first = result.elapsed_ms if first_run_ms is None else first_run_ms
        self.first_times_by_size.setdefault(size, []).append(first)
        camera, height = record.get("camera"), record.get("height")
        for d, o in match.tp:
            if d.node is None:
                self.id_unknown += 1
            elif d.node == o["name"]:
                self.id_correct += 1
            else:
                self.id_wrong += 1
            res = stripes_resolved(o, camera, height)
            if res is not None:
                truth_f = float(o["fingerprint"]["frequency_hz"])
                f_ok = d.fingerprint is not None and abs(d.fingerprint.frequency_hz / truth_f - 1.0) <= FREQ_TOLERANCE
                if res.periods >= RESOLVE_MIN_PERIODS:
                    self.periods3 += 1
                    self.periods3_freq_ok += int(f_ok)
                if res.resolved:
                    self.resolvable += 1
                    self.res_freq_ok += int(f_ok)
                    if d.node is None:
                        self.res_unknown += 1
                    elif d.node == o["name"]:
                        self.res_correct += 1
                    else:
                        self.res_wrong += 1
            if d.fingerprint is not None:
                self.fp_known += 1
                truth = o["fingerprint"]
                self.freq_errors.append(abs(d.fingerprint.frequency_hz / truth["frequency_hz"] - 1.0))
                self.modulation_right += int(d.fingerprint.modulation == truth["modulation"])
                if truth["modulation"] == "pwm" and d.fingerprint.modulation == "pwm":
                    self.duty_errors.append(abs(d.fingerprint.duty_cycle - truth["duty_cycle"]))
        self.id_on_false_alarms += sum(1 for d in match.fp if d.node is not None)
        visible = sum(1 for o in record["objects"] if o.get("bbox") and not o.get("ignore"))
        if visible >= 2:
            self.frames_localisable += 1
        if result.pose is not None:
            self.frames_with_pose += 1
            truth = Pose(**record["pose"])
            self.pos_errors.append(math.hypot(result.pose.pose.x - truth.x, result.pose.pose.y - truth.y))
            self.yaw_errors.append(abs(math.degrees(wrap_angle(result.pose.pose.yaw - truth.yaw))))
        if match.fn or match.fp:
            self.failures.append(
                {
                    "frame": frame_id,
                    "misses": [{"bbox": o["bbox"], "name": o["name"]} for o in match.fn],
                    "false_alarms": [{"bbox": list(d.bbox), "score": d.score} for d in match.fp],
                }
            )

    def summary(self) -> dict:
        p = self.tp / (self.tp + self.fp) if self.tp + self.fp else 1.0
        r = self.tp / (self.tp + self.fn) if self.tp + self.fn else 1.0
        f1 = 2 * p * r / (p + r) if p + r else 0.0
        ided = self.id_correct + self.id_wrong
        return {
            "detector": self.name,
            "frames": self.frames,
            "ground_truth": self.tp + self.fn,
            "tp": self.tp,
            "fp": self.fp,
            "fn": self.fn,
            "ignored_found": self.ignored,
            "precision": round(p, 5),
            "recall": round(r, 5),
            "f1": round(f1, 5),
            "identification": {
                "correct": self.id_correct,
                "wrong": self.id_wrong,
                "unknown": self.id_unknown,
                "accuracy_of_identified": round(self.id_correct / ided, 5) if ided else None,
                "named_false_alarms": self.id_on_false_alarms,
                "wrong_share_of_detections": (
                    round((self.id_wrong + self.id_on_false_alarms) / (self.tp + self.fp), 5)
                    if self.tp + self.fp
                    else None
                ),
                "resolvable": {
                    "rule": f"periods >= {RESOLVE_MIN_PERIODS:g} and stripe contrast >= {RESOLVE_MIN_CONTRAST:g}",
                    "nodes": self.resolvable,
                    "correct": self.res_correct,
                    "wrong": self.res_wrong,
                    "unknown": self.res_unknown,
                    "accuracy": round(self.res_correct / self.resolvable, 5) if self.resolvable else None,
                    "accuracy_ci95": _wilson(self.res_correct, self.resolvable),
                    "frequency_within_1pct": round(self.res_freq_ok / self.resolvable, 5) if self.resolvable else None,
                    "frequency_within_1pct_ci95": _wilson(self.res_freq_ok, self.resolvable),
                },
                "three_periods_visible": {
                    "nodes": self.periods3,
                    "frequency_within_1pct": round(self.periods3_freq_ok / self.periods3, 5) if self.periods3 else None,
                },
            },
            "fingerprint": {
                "read": self.fp_known,
                "frequency_rel_error_median": _q(self.freq_errors, 50, 5),
                "duty_abs_error_median": _q(self.duty_errors, 50, 4),
                "modulation_accuracy": round(self.modulation_right / self.fp_known, 4) if self.fp_known else None,
            },
            "localisation": {
                "frames_with_pose": self.frames_with_pose,
                "frames_with_two_visible_nodes": self.frames_localisable,
                "position_error_m_median": _q(self.pos_errors, 50, 4),
                "position_error_m_p95": _q(self.pos_errors, 95, 4),
                "yaw_error_deg_median": _q(self.yaw_errors, 50, 3),
                "yaw_error_deg_p95": _q(self.yaw_errors, 95, 3),
            },
            "ms_per_frame_median": _q(self.times_ms, 50, 3),
            "ms_per_frame_p95": _q(self.times_ms, 95, 3),
            "ms_per_frame_median_by_size": {k: _q(v, 50, 3) for k, v in sorted(self.times_by_size.items())},
            "ms_per_frame_median_first_run_by_size": {
                k: _q(v, 50, 3) for k, v in sorted(self.first_times_by_size.items())
            },
        }


def _wilson(k: int, n: int) -> list[float] | None:
    """The 95 % Wilson interval of a share of ``k`` in ``n``: a set's few dozen
    resolvable nodes pin a share down only that far (40 of 40 read right: 0.91-1.0)."""
    if not n:
        return None
    from scipy.stats import binomtest  # only the scoring needs scipy.stats (slow to import)

    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    return [round(float(ci.low), 4), round(float(ci.high), 4)]


def _q(values: list[float], pct: float, digits: int) -> float | None:
    return round(float(np.percentile(values, pct)), digits) if values else None


def frame_inputs(record: dict) -> tuple[Camera, list[NodeLight]]:
    """The camera (with its row time, as the robot reports it) and the applied lights."""
    return Camera(**record["camera"]), [NodeLight(**n) for n in record["nodes"]]


def evaluate(
    frames: Iterable[tuple[str, np.ndarray, dict]],
    detectors: list[str],
    progress: Callable[[int], None] | None = None,
    repeats: int = 1,
) -> dict[str, DetectorScore]:
    """Run each detector's full pipeline on ``(frame_id, image, record)`` triples,
    ``repeats`` times a frame, the detectors interleaved frame by frame (so both see
    the same machine load). The fastest run is timed, as timeit does against the
    machine's noise; the first, a frame as it comes (its data and the path it takes
    through the code new to the CPU's caches and branch predictors), is kept beside it.
    """
    if repeats < 1:
        raise ValueError("repeats must be at least 1")
    scores = {name: DetectorScore(name) for name in detectors}
    instances = {name: detector_named(name) for name in detectors}
    for i, (frame_id, image, record) in enumerate(frames):
        camera, nodes = frame_inputs(record)
        for name in detectors:
            runs = [process_frame(image, camera, nodes, instances[name]) for _ in range(repeats)]
            best = min(runs, key=lambda r: r.elapsed_ms)  # the same result each run: only the time differs
            scores[name].add(best, record, frame_id, first_run_ms=runs[0].elapsed_ms)
        if progress:
            progress(i + 1)
    return scores
