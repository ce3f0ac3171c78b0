"""The rule that says which nodes a frame resolves the stripes of, and what the
pipeline does with the ones it does not."""

import numpy as np
import pytest

from detection.detectors.base import Detection
from detection.evaluation import DetectorScore, stripe_contrast, stripes_resolved
from detection.identify import identify
from detection.lights import Fingerprint, NodeLight
from detection.pipeline import FrameResult

CAMERA = {"row_time_us": 40.0, "exposure_us": 100.0}


def node(f=2000.0, duty=0.5, cy=240.0, radius=30.0, modulation="pwm", level=None):
    obj = {
        "name": "A",
        "center": [320.0, cy],
        "radius": radius,
        "bbox": [290.0, cy - radius, 60.0, 2 * radius],
        "fingerprint": {"modulation": modulation, "frequency_hz": f, "duty_cycle": duty},
    }
    if level is not None:
        obj["on_level_dn"] = level
    return obj


def test_a_short_exposure_keeps_a_pwm_stripes_full_swing_and_a_long_one_loses_it():
    assert stripe_contrast("pwm", 1000.0, 0.5, 100.0) == pytest.approx(1.0)
    # A 0.2-duty pulse under a 0.4-period exposure reaches half its on level.
    assert stripe_contrast("pwm", 1000.0, 0.2, 400.0) == pytest.approx(0.5, abs=0.01)
    assert stripe_contrast("pwm", 1000.0, 0.5, 2000.0) < 0.01


def test_a_sine_loses_the_sinc_of_its_exposure():
    assert stripe_contrast("sin", 1000.0, 0.5, 500.0) == pytest.approx(0.6366, abs=0.005)


def test_a_saturated_node_whose_dips_stay_above_full_scale_shows_no_stripes():
    # A 0.5-period exposure over a 0.4-period dip: the dip falls to 20 % of the on level.
    assert stripe_contrast("pwm", 1000.0, 0.6, 500.0, on_level_dn=2000.0) == 0.0
    assert stripe_contrast("pwm", 1000.0, 0.6, 500.0, on_level_dn=200.0) == pytest.approx(0.8)
    # Dips that still reach the floor show the full swing however bright the node.
    assert stripe_contrast("pwm", 1000.0, 0.6, 300.0, on_level_dn=2000.0) == pytest.approx(1.0)


def test_a_node_is_resolved_with_three_periods_across_it_and_sharp_stripes():
    # 2000 Hz at 40 µs rows: 12.5 rows a period, 60 rows of node: 4.8 periods.
    res = stripes_resolved(node(2000.0), CAMERA, 480)
    assert res.periods == pytest.approx(4.8) and res.resolved
    # 1000 Hz: 2.4 periods.
    assert not stripes_resolved(node(1000.0), CAMERA, 480).resolved
    # Washed out by a long exposure.
    assert not stripes_resolved(node(2000.0), {"row_time_us": 40.0, "exposure_us": 5000.0}, 480).resolved


def test_only_the_rows_inside_the_frame_count():
    res = stripes_resolved(node(2000.0, cy=475.0), CAMERA, 480)  # 35 of its 60 rows
    assert res.periods == pytest.approx(35 * 2000 * 40e-6) and not res.resolved


def test_the_score_reports_identification_on_resolved_nodes():
    s = DetectorScore("x")
    objects = [node(2000.0), dict(node(500.0, cy=100.0), name="B", bbox=[290.0, 70.0, 60.0, 60.0])]
    record = {"objects": objects, "pose": {"x": 0, "y": 0, "yaw": 0}, "camera": CAMERA, "height": 480}
    a = Detection(320.0, 240.0, 30.0, 0.9, (290.0, 210.0, 60.0, 60.0), Fingerprint("pwm", 2010.0, 0.5), node="A")
    b = Detection(320.0, 100.0, 30.0, 0.9, (290.0, 70.0, 60.0, 60.0))
    s.add(FrameResult(640, 480, 1.0, [a, b], None, "x"), record, "f0")
    out = s.summary()["identification"]
    assert out["resolvable"]["nodes"] == 1 and out["resolvable"]["correct"] == 1
    assert out["resolvable"]["frequency_within_1pct"] == 1.0
    assert out["unknown"] == 1 and out["wrong_share_of_detections"] == 0.0


def test_a_duty_blurred_into_a_bound_still_names_its_node_by_frequency():
    nodes = [NodeLight("A", 0, 0, "pwm", 2000.0, 0.2), NodeLight("B", 1, 0, "pwm", 2600.0, 0.5)]
    d = Detection(0, 0, 10, 1, (0, 0, 20, 20), Fingerprint("pwm", 2005.0, 0.45))
    identify([d], nodes)
    assert d.node is None  # 0.45 is no 0.2 ...
    d.extra["duty_range"] = (0.0, 0.57)  # ... unless the exposure made every pulse read wide
    identify([d], nodes)
    assert d.node == "A"


# --- what the renderer records: the contrast that three of a node's periods keep


def _pwm_rows(periods: int, period_rows: int, dips: list[float]) -> np.ndarray:
    """A row signal of whole PWM periods (DN): on at 255, each period's dip at its level."""
    rows = []
    for i in range(periods):
        rows += [255.0] * (period_rows - 3) + [dips[i % len(dips)]] * 3
    return np.array(rows)


def test_the_recorded_contrast_is_what_three_periods_keep_not_one_dip():
    from detection.render.frame import Optics, _recorded_contrast
    from detection.render.physics import Waveform

    wave, optics = Waveform("pwm", 1000.0, 0.8), Optics(bloom=0.0)
    # Far over full scale, blooming fills every dip but the one at the disk's edge.
    one_dip = _pwm_rows(5, 20, [0.0, 240.0, 240.0, 240.0, 240.0])
    assert _recorded_contrast(wave, one_dip, 2550.0, optics, 20.0) == pytest.approx(15 / 255)
    assert _recorded_contrast(wave, one_dip, 2550.0, optics) == pytest.approx(1.0)  # no period known: peak to peak
    # A steady pattern keeps its swing in every period, whatever its phase.
    steady = _pwm_rows(5, 20, [51.0])[7:]
    assert _recorded_contrast(wave, steady, 2550.0, optics, 20.0) == pytest.approx(204 / 255)
    # Under three whole periods there is no third one to ask: peak to peak.
    assert _recorded_contrast(wave, one_dip[:50], 2550.0, optics, 20.0) == pytest.approx(1.0)


def test_the_renderer_asks_for_the_periods_the_rule_needs():
    from detection.evaluation import RESOLVE_MIN_PERIODS
    from detection.render.frame import CONTRAST_PERIODS

    assert CONTRAST_PERIODS == RESOLVE_MIN_PERIODS
