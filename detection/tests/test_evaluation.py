import numpy as np
import pytest

from detection.detectors.base import Detection
from detection.evaluation import DetectorScore, box_iou, match_frame
from detection.pipeline import FrameResult


def det(x, y, w=20.0, h=20.0, score=0.9, node=None):
    return Detection(x + w / 2, y + h / 2, w / 2, score, (x, y, w, h), node=node)


def obj(x, y, name="A", ignore=False, w=20.0, h=20.0):
    return {"bbox": [x, y, w, h], "name": name, "ignore": ignore, "fingerprint": {}}


def test_boxes_overlapping_by_half_or_more_match():
    assert box_iou([0, 0, 10, 10], [0, 0, 10, 10]) == 1.0
    assert abs(box_iou([0, 0, 10, 10], [5, 0, 10, 10]) - 1 / 3) < 1e-9
    m = match_frame([det(0, 0), det(100, 100)], [obj(2, 2), obj(300, 300, "B")])
    assert len(m.tp) == 1 and len(m.fp) == 1 and [o["name"] for o in m.fn] == ["B"]


def test_a_detection_is_used_once():
    m = match_frame([det(0, 0, score=0.9), det(1, 1, score=0.5)], [obj(0, 0)])
    assert len(m.tp) == 1 and len(m.fp) == 1 and m.tp[0][0].score == 0.9


def test_an_ignored_node_is_neither_a_miss_nor_a_false_alarm():
    m = match_frame([det(0, 0, w=8, h=8)], [obj(0, 0, ignore=True), obj(200, 200, "B", ignore=True)])
    assert (len(m.tp), len(m.fp), len(m.fn), m.ignored) == (0, 0, 0, 1)


def test_the_score_counts_identification_and_precision_recall():
    s = DetectorScore("x")
    record = {"objects": [obj(0, 0, "A"), obj(50, 0, "B"), obj(100, 0, "C")], "pose": {"x": 0, "y": 0, "yaw": 0}}
    dets = [det(0, 0, node="A"), det(50, 0, node="C"), det(100, 0), det(300, 300)]
    s.add(FrameResult(640, 480, 2.0, dets, None, "x"), record, "f0")
    out = s.summary()
    assert (out["tp"], out["fp"], out["fn"]) == (3, 1, 0)
    assert out["identification"]["correct"] == 1
    assert out["identification"]["wrong"] == 1
    assert out["identification"]["unknown"] == 1
    assert out["precision"] == 0.75 and out["recall"] == 1.0
    assert s.failures[0]["false_alarms"][0]["bbox"] == [300, 300, 20.0, 20.0]


@pytest.mark.parametrize(
    ("ok", "n", "low", "high"), [(40, 40, 0.9124, 1.0), (39, 40, 0.8712, 0.9956), (0, 5, 0.0, 0.4345)]
)
def test_the_resolvable_shares_carry_their_95_percent_wilson_interval(ok, n, low, high):
    s = DetectorScore("x")
    s.resolvable, s.res_correct, s.res_freq_ok = n, ok, ok
    resolved = s.summary()["identification"]["resolvable"]
    assert resolved["accuracy_ci95"] == pytest.approx([low, high], abs=1e-4)
    assert resolved["frequency_within_1pct_ci95"] == pytest.approx([low, high], abs=1e-4)
    assert DetectorScore("y").summary()["identification"]["resolvable"]["accuracy_ci95"] is None


def test_each_frame_runs_repeats_times_the_fastest_timed_and_the_first_kept(monkeypatch):
    from detection import evaluation
    from detection.render.dataset import frame_record, frame_specs, render_spec

    runs = []

    def timed(*args):  # the real pipeline, its times noted
        result = real(*args)
        runs.append(result.elapsed_ms)
        return result

    real = evaluation.process_frame
    monkeypatch.setattr(evaluation, "process_frame", timed)
    frames = []
    for i, (spec, rng) in enumerate(frame_specs("thesis", 21, 4)):
        rendered = render_spec(spec, rng)
        frames.append((f"f{i}", rendered.image, frame_record(spec, rendered, f"{i}.png")))
    out = evaluation.evaluate(frames, ["blob"], repeats=3)["blob"].summary()
    assert len(runs) == 12
    by_frame = [runs[k : k + 3] for k in range(0, 12, 3)]
    median = lambda values: float(np.percentile(values, 50))  # noqa: E731
    assert out["ms_per_frame_median_by_size"]["640x480"] == round(median([min(r) for r in by_frame]), 3)
    assert out["ms_per_frame_median_first_run_by_size"]["640x480"] == round(median([r[0] for r in by_frame]), 3)
    with pytest.raises(ValueError, match="at least 1"):
        evaluation.evaluate(frames, ["blob"], repeats=0)
