import math

import numpy as np
import pytest

from detection import fingerprint
from detection.detectors import get_detector
from detection.evaluation import frame_inputs
from detection.fingerprint import REFINE_OFFSETS, _aliased_dip_train, _dip_period, read_stripes
from detection.fingerprint_kernels import (
    explained_variance,
    harmonic_peak,
    levels_and_detrended,
    quadratic_basis,
    refine_frequency,
    stripe_period,
)
from detection.imageio import decode_image
from detection.lights import NodeLight
from detection.pipeline import process_frame
from detection.render.dataset import frame_record, render_spec
from detection.render.frame import Optics
from detection.render.presets import sample_frame
from detection.tests import frames


def reading(node: NodeLight, row_time_us=20.0, exposure_us=60.0, level=400.0, radius_m=0.06, phase=0.3):
    cam = frames.camera(row_time_us=row_time_us, exposure_us=exposure_us)
    image, _, _ = frames.render([frames.node_source(node, phase=phase, radius_m=radius_m)], cam=cam, level=level)
    dets = get_detector("blob").detect(image)
    if not dets:
        return None  # the node was dark in all its rows
    (det,) = dets
    return read_stripes(image[:, :, 1], det, cam.resolved(640, 480))


@pytest.mark.parametrize(("frequency", "duty"), [(2000.0, 0.3), (3000.0, 0.5), (4500.0, 0.7)])
def test_it_reads_the_frequency_and_duty_cycle_of_a_pwm_node(frequency, duty):
    r = reading(NodeLight("A", 0.0, 0.0, "pwm", frequency, duty), level=200.0)
    assert r.fingerprint is not None, r.reason
    assert r.fingerprint.modulation == "pwm"
    assert r.fingerprint.frequency_hz == pytest.approx(frequency, rel=0.03)
    assert r.fingerprint.duty_cycle == pytest.approx(duty, abs=0.08)
    assert 0.0 < r.fingerprint.confidence <= 1.0


def test_saturation_biases_the_duty_cycle_by_at_most_exposure_over_period():
    # 4000 Hz, 20 µs rows: 12.5 rows a period; a 60 µs exposure is 3 rows of it.
    r = reading(NodeLight("A", 0.0, 0.0, "pwm", 4000.0, 0.5), level=900.0)
    assert r.fingerprint is not None and r.fingerprint.frequency_hz == pytest.approx(4000.0, rel=0.03)
    assert 0.5 - 0.02 <= r.fingerprint.duty_cycle <= 0.5 + 3 / 12.5


def test_far_over_full_scale_the_optics_blur_is_allowed_for_in_the_duty_range():
    # 14 times full scale, a 10 µs exposure (0.03 of a period): the clipped stripes
    # read some 0.25 too wide from the optics' blur alone; the reading says so.
    r = reading(NodeLight("A", 0.0, 0.0, "pwm", 3000.0, 0.4), exposure_us=10.0, level=3000.0)
    assert r.fingerprint is not None and r.fingerprint.duty_cycle > 0.55
    assert r.duty_range is not None and r.duty_range[0] <= 0.4 <= r.duty_range[1]


def test_a_node_far_over_full_scale_with_narrow_dips_is_read(monkeypatch):
    # 12 times full scale, a 495 µs exposure: the clipped profile is flat but for one
    # narrow dip a period, which three harmonics explain only about half of.
    node = NodeLight("A", 0.0, 0.0, "pwm", 1644.0, 0.2)
    r = reading(node, exposure_us=495.0, level=2700.0, radius_m=0.077, row_time_us=25.0)
    assert r.fingerprint is not None, r
    assert r.fingerprint.frequency_hz == pytest.approx(1644.0, rel=0.01)
    assert r.r2 < 0.55
    monkeypatch.setattr(fingerprint, "MIN_R2_CLIPPED", 0.55)
    # Past the harmonic fit's bar the dips' spacing reads it too; without either, nothing does.
    r = reading(node, exposure_us=495.0, level=2700.0, radius_m=0.077, row_time_us=25.0)
    assert r.fingerprint is not None and r.fingerprint.frequency_hz == pytest.approx(1644.0, rel=0.01)
    monkeypatch.setattr(fingerprint, "DIP_MIN_COUNT", 99)
    assert reading(node, exposure_us=495.0, level=2700.0, radius_m=0.077, row_time_us=25.0).reason == "not_periodic"


def test_it_tells_a_sine_from_a_pwm():
    r = reading(NodeLight("S", 0.0, 0.0, "sin", 2500.0, 0.5), level=200.0)
    assert r.fingerprint is not None, r.reason
    assert r.fingerprint.modulation == "sin"
    assert r.fingerprint.frequency_hz == pytest.approx(2500.0, rel=0.03)


def test_it_answers_unknown_when_fewer_than_two_periods_cross_the_node():
    # 300 Hz with 20 µs rows: 167 rows a period across a 60-row node. Whatever the
    # phase, the reading never guesses; where an edge crosses the node it says why.
    readings = [reading(NodeLight("A", 0.0, 0.0, "pwm", 300.0, 0.5), phase=p) for p in (0.0, 0.2, 0.4, 0.6, 0.8)]
    reasons = {r.reason for r in readings if r is not None}
    assert "too_few_periods" in reasons
    assert reasons <= {"too_few_periods", "washed_out", "not_periodic"}  # unknown, never a guess


def test_it_answers_unknown_when_a_long_exposure_washes_the_stripes_out():
    r = reading(NodeLight("A", 0.0, 0.0, "pwm", 2000.0, 0.5), exposure_us=5000.0, level=300.0)
    assert r.fingerprint is None and r.reason == "washed_out"


def test_without_a_row_time_there_is_no_fingerprint():
    image, _, _ = frames.render([frames.node_source(frames.THREE_NODES[0])])
    (det,) = get_detector("blob").detect(image)
    r = read_stripes(image[:, :, 1], det, frames.camera(row_time_us=None))
    assert r.fingerprint is None and r.reason == "no_row_time"


@pytest.mark.parametrize(("phase", "radius_m"), [(0.3, 0.06), (0.6, 0.06), (0.0, 0.08), (0.3, 0.08), (0.6, 0.08)])
def test_far_over_full_scale_a_train_of_narrow_dips_is_read_by_their_spacing(phase, radius_m):
    # 1640 Hz, 36 µs rows: 17 rows a period, its 0.2 off time (3.4 rows) a dip a row
    # or two deep in a field 3.5 times full scale and clipped; three harmonics explain
    # some 0.42 of the profile, which was rejected as not periodic (hard 444469 f74).
    node = NodeLight("A", 0.0, 0.0, "pwm", 1640.0, 0.8)
    r = reading(node, row_time_us=36.0, exposure_us=89.0, level=1400.0, phase=phase, radius_m=radius_m)
    assert r.fingerprint is not None, r.reason
    assert r.fingerprint.frequency_hz == pytest.approx(1640.0, rel=0.01)


def test_dips_missing_at_the_profile_s_end_are_not_a_train():
    prof = np.full(40, 250.0)
    prof[[20, 25, 30, 35]] = 60.0  # 20 rows clipped flat before the first dip
    assert _dip_period(prof, 60.0, 250.0) == 0.0
    prof[[5, 10, 15]] = 60.0
    assert _dip_period(prof, 60.0, 250.0) == pytest.approx(5.0)


# Recorded on hard seed 818001 (frame 1436): a PWM of 3485 Hz and 70 % duty (6.98 rows
# a period, 41.1 µs rows) 2.3 times over full scale, its clipped rows within
# CLIPPED_PROFILE_REACH: a dip a row wide every 7 rows. The harmonic fit read it at
# 3.50 rows (twice the frequency), whose folded harmonics explain it as well.
DIP_TRAIN = [
    247.0, 247.0, 247.0, 116.9, 245.9, 247.0, 247.0, 247.0, 247.0, 247.0, 122.8, 247.0, 247.0, 247.0, 247.0, 247.0,
    247.0, 125.7, 247.0, 247.0, 247.0, 247.0, 247.0, 247.0, 128.1, 247.0, 247.0, 247.0, 247.0, 247.0, 247.0, 128.2,
    247.0, 247.0, 247.0, 247.0, 247.0, 247.0, 126.7, 247.0, 247.0, 247.0, 247.0, 247.0, 247.0, 123.4, 247.0, 247.0,
    247.0, 247.0, 247.0, 247.0, 120.8, 247.0, 247.0, 247.0, 247.0, 247.0, 247.0, 113.8, 247.0, 247.0,
]  # fmt: skip


def test_a_harmonic_period_that_divides_the_dips_spacing_is_an_alias_of_it():
    prof = np.array(DIP_TRAIN)
    assert _aliased_dip_train(prof, 122.79, 247.0, 3.5013) == pytest.approx(7.0)
    assert _aliased_dip_train(prof, 122.79, 247.0, 7.0) == 0.0  # read at its own period
    assert _aliased_dip_train(prof, 122.79, 247.0, 6.2) == 0.0  # no whole number of periods
    # Shallow dips half way between the deep ones: a period of 3.5 rows whose every
    # other dip the rows catch between them. The harmonic reading stands.
    halfway = prof.copy()
    halfway[[7, 14, 21, 28, 35, 42, 49, 56]] = 200.0
    assert _aliased_dip_train(halfway, 122.79, 247.0, 3.5013) == 0.0


def test_a_clipped_train_of_dips_is_read_at_their_spacing_not_at_a_multiple_of_it(monkeypatch):
    # The harmonic search is made to return twice the frequency of a 7-row dip train
    # on a clipped node (as on the recorded frame): the reading refines the fit at
    # the dips' spacing.
    node = NodeLight("A", 0.0, 0.0, "pwm", 3485.0, 0.7)
    frame = dict(row_time_us=41.1, exposure_us=102.0, level=580.0, radius_m=0.076, phase=0.1)
    search = fingerprint.stripe_period

    def twice(y, *args):
        f, explained, half, total, refined = search(y, *args)
        return 2.0 * f, explained, half, total, refined

    monkeypatch.setattr(fingerprint, "stripe_period", twice)
    r = reading(node, **frame)
    assert r.fingerprint is not None and r.fingerprint.frequency_hz == pytest.approx(3485.0, rel=0.01), r
    monkeypatch.setattr(fingerprint, "ALIAS_MIN_FACTOR", 10**6)
    r = reading(node, **frame)
    assert r.fingerprint is not None and r.fingerprint.frequency_hz == pytest.approx(2 * 3485.0, rel=0.02), r


def test_the_batched_harmonic_fit_explains_what_least_squares_does():
    rng = np.random.default_rng(4)
    n, f = 70, 0.061
    t = np.arange(n)
    y = np.where((t * f) % 1.0 < 0.3, 40.0, 0.0) + rng.normal(0, 2, n)
    basis = quadratic_basis(n)
    y = y - basis @ (basis.T @ y)
    cols = [*basis.T] + [g(2 * np.pi * k * f * t) for k in (1, 2, 3) for g in (np.cos, np.sin)]
    a = np.column_stack(cols)
    coef, *_ = np.linalg.lstsq(a, y, rcond=None)
    explained = explained_variance(y, basis, np.array([f]), n >= fingerprint.ALIASED_HARMONICS_MIN_ROWS)[0]
    assert explained == pytest.approx(float(y @ (a @ coef)), rel=1e-6)


@pytest.mark.parametrize("duty", [0.2, 0.4, 0.6, 0.8])
def test_a_node_crossed_by_one_and_a_half_periods_is_never_misread(duty):
    # 1250 Hz with 20 µs rows: 40 rows a period across a 55-row node. A faster
    # period fits such a profile about as well; the reading must not name one.
    for phase in (0.0, 0.15, 0.3, 0.45, 0.6, 0.75, 0.9):
        r = reading(NodeLight("A", 0.0, 0.0, "pwm", 1250.0, duty), phase=phase)
        if r is not None and r.fingerprint is not None:
            assert r.fingerprint.frequency_hz == pytest.approx(1250.0, rel=0.03), (phase, r)


@pytest.mark.parametrize(("frequency", "exposure_us"), [(15000.0, 42.0), (16000.0, 30.0)])
def test_it_reads_a_period_of_three_rows_on_a_clipped_node(frequency, exposure_us, monkeypatch):
    # About 3.2 rows a period with 20 µs rows: the 2nd and 3rd harmonics are folded
    # back by the row sampling, and clipping four times over full scale sharpens the
    # dips; only a fit with the folded harmonics explains the profile.
    node = NodeLight("A", 0.0, 0.0, "pwm", frequency, 0.4)
    r = reading(node, exposure_us=exposure_us, level=1000.0, radius_m=0.08)
    assert r.fingerprint is not None, r
    assert r.fingerprint.frequency_hz == pytest.approx(frequency, rel=0.01)
    monkeypatch.setattr(fingerprint, "ALIASED_HARMONICS_MIN_ROWS", 10**6)
    plain = reading(node, exposure_us=exposure_us, level=1000.0, radius_m=0.08)
    # Without them: no reading, a wrong one, or a fit that explains far less.
    assert (
        plain.fingerprint is None
        or plain.fingerprint.frequency_hz != pytest.approx(frequency, rel=0.01)
        or plain.r2 < r.r2 - 0.15
    )


def _with_and_without(monkeypatch, setting: tuple[str, object], node: NodeLight, **frame):
    """The node's reading, and its reading with one of the module's constants changed (``setting``)."""
    read = reading(node, **frame)
    monkeypatch.setattr(fingerprint, *setting)
    return read, reading(node, **frame)


def _read_within_and_off_without(monkeypatch, setting: tuple[str, object], node: NodeLight, rel: float, **frame):
    """The node is read within ``rel`` of its frequency as the module stands, and more
    than 1 % off with ``setting`` (one of its constants changed)."""
    r, changed = _with_and_without(monkeypatch, setting, node, **frame)
    assert r.fingerprint is not None and r.fingerprint.frequency_hz == pytest.approx(node.frequency_hz, rel=rel), r
    assert changed.fingerprint is not None, changed
    assert abs(changed.fingerprint.frequency_hz / node.frequency_hz - 1.0) > 0.01, changed


def test_a_clipped_node_of_a_3_5_row_period_on_a_short_profile_is_not_read_at_half_its_frequency(monkeypatch):
    # 14 205 Hz with 20 µs rows: 3.5 rows a period on a 17 px node five times over full
    # scale, whose clipped profile keeps 27 rows. Without the folded harmonics the fit
    # at half the frequency explains it best (and passes every check).
    node = NodeLight("A", 0.0, 0.0, "pwm", 14205.0, 0.3)
    r, plain = _with_and_without(
        monkeypatch, ("ALIASED_HARMONICS_MIN_ROWS", 32), node, exposure_us=40.0, level=1288.0, radius_m=0.034, phase=0.6
    )
    assert r.fingerprint is not None, r
    assert r.fingerprint.frequency_hz == pytest.approx(14205.0, rel=0.01)
    assert plain.fingerprint is not None and plain.fingerprint.frequency_hz == pytest.approx(0.5 * 14205.0, rel=0.02)


@pytest.mark.parametrize(
    "setting",
    [
        # Three harmonics alone read it 1.4 % slow.
        pytest.param(("BLOOM_FIT_MAX_PERIODS", 0.0), id="without the sensor model"),
        # From an on level of 3 times full scale alone, every start of the fit ends in
        # a basin whose period reads it 1.4 % slow.
        pytest.param(("BLOOM_FIT_LEVELS", np.array([3.0])), id="from one on level"),
    ],
)
def test_a_bloomed_clipped_node_of_few_periods_is_read_by_the_sensor_model(monkeypatch, setting):
    # 3300 Hz with 20 µs rows (15 rows a period) on a node 6.4 times over full scale:
    # its clipped profile keeps 2.8 periods, whose dips the blooming fills. The
    # bloom-aware model reads it within 0.5 %.
    node = NodeLight("A", 0.0, 0.0, "pwm", 3300.0, 0.6)
    _read_within_and_off_without(
        monkeypatch, setting, node, 0.005, exposure_us=20.0, level=1600.0, radius_m=0.05, phase=0.1
    )


def test_the_sensor_model_is_fitted_to_the_rows_near_the_rim_too(monkeypatch):
    # 3000 Hz, 20 µs rows (16.7 rows a period), 4.7 times over full scale: the clipped
    # share of the profile holds 2.5 periods, and the model fitted to it alone reads
    # the node 1.1 % fast; with the rows to PROFILE_REACH, a dip more, within 0.5 %.
    # (On the test frames this is not always the better side: of 32 such nodes it
    # mended one and put two others off; on ten hard sets it mended 6 and put 2 off.)
    node = NodeLight("A", 0.0, 0.0, "pwm", 3000.0, 0.6)
    _read_within_and_off_without(
        monkeypatch,
        ("BLOOM_FIT_REACH", fingerprint.CLIPPED_PROFILE_REACH),
        node,
        0.005,
        exposure_us=70.0,
        level=1200.0,
        radius_m=0.05,
        phase=0.1,
    )


def test_a_clipped_sine_whose_shallow_dips_form_a_train_is_not_washed_out(monkeypatch):
    # 3500 Hz, 20 µs rows (14.3 rows a period), a sine 12 times over full scale and a
    # 40 µs exposure: blooming fills its troughs to within 0.09 of the clip, under
    # MIN_DEPTH, but its dips are a train, evenly spaced.
    node = NodeLight("A", 0.0, 0.0, "sin", 3500.0, 0.5)
    r, plain = _with_and_without(
        monkeypatch, ("DIP_TRAIN_MIN_DEPTH", math.inf), node, exposure_us=40.0, level=3000.0, radius_m=0.06
    )
    assert r.fingerprint is not None and r.fingerprint.frequency_hz == pytest.approx(3500.0, rel=0.005)
    assert plain.fingerprint is None and plain.reason == "washed_out"


def test_a_train_of_dips_a_row_wide_and_a_few_dn_deep_stays_washed_out(monkeypatch):
    # 3000 Hz, a sine 14 times over full scale, 60 µs: one row a period dips 11-19 DN,
    # which places the dips only to the row; read anyway, it would be 2 % off.
    node = NodeLight("A", 0.0, 0.0, "sin", 3000.0, 0.5)
    r, guessed = _with_and_without(
        monkeypatch, ("DIP_TRAIN_MIN_DEPTH", 0.0), node, exposure_us=60.0, level=3500.0, radius_m=0.06
    )
    assert r.fingerprint is None and r.reason == "washed_out"
    assert guessed.fingerprint is not None and abs(guessed.fingerprint.frequency_hz / 3000.0 - 1.0) > 0.01


def test_a_short_pwm_profile_below_full_scale_is_read_by_the_pulse_train_model(monkeypatch):
    # 6000 Hz, 20 µs rows (8.3 rows a period), 60 % duty on a node 13 px in radius:
    # 2.8 periods in view. Three harmonics read it 1.6 % slow; the model within 0.5 %.
    node = NodeLight("A", 0.0, 0.0, "pwm", 6000.0, 0.6)
    _read_within_and_off_without(
        monkeypatch,
        ("PULSE_FIT_MAX_PERIODS", 0.0),
        node,
        0.005,
        exposure_us=30.0,
        level=200.0,
        radius_m=0.025,
        phase=0.1,
    )


def test_the_pulse_train_model_leaves_a_sine_to_the_harmonics(monkeypatch):
    # A sine of 3.4 periods is no pulse train: the model's fit leaves more than the
    # harmonics' and is not taken; taken anyway, it would read the sine 0.4 % fast.
    node = NodeLight("A", 0.0, 0.0, "sin", 6000.0, 0.5)
    r, forced = _with_and_without(
        monkeypatch,
        ("PULSE_FIT_MAX_RESIDUAL_SHARE", math.inf),
        node,
        exposure_us=30.0,
        level=200.0,
        radius_m=0.03,
        phase=0.6,
    )
    assert r.fingerprint is not None and r.fingerprint.frequency_hz == pytest.approx(6000.0, rel=0.002)
    assert forced.fingerprint is not None
    off, forced_off = (abs(x.fingerprint.frequency_hz / 6000.0 - 1.0) for x in (r, forced))
    assert forced_off > 0.003 and forced_off > 2 * off  # the pulse fit, taken, reads it 0.4 % fast


def hard_frame(seed: int, index: int):
    """Frame ``index`` of the hard set ``seed`` (``render_dataset --preset hard --seed``),
    decoded, with its camera, its nodes' lights and its ground truth by node name."""
    rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(index + 1)[index])
    spec = sample_frame("hard", rng)
    rendered = render_spec(spec, rng)
    record = frame_record(spec, rendered, "frame" + rendered.extension)
    gray = decode_image(rendered.encoded, "frame", gray=True)
    camera, nodes = frame_inputs(record)
    return gray, camera, nodes, {o["name"]: o for o in record["objects"]}


def detection_of(result, truth: dict):
    """The detection whose centre lies on the node of ground truth ``truth``."""
    (cx, cy), radius = truth["center"], truth["radius"]
    (det,) = [d for d in result.detections if math.hypot(d.cx - cx, d.cy - cy) < 0.5 * radius]
    return det


def test_a_node_read_at_twice_its_frequency_does_not_take_the_name_of_the_node_showing_it():
    # Hard set 760934, frame 183: node-1 (PWM 2917 Hz, 80 %, 26.9 µs rows: 12.75 rows
    # a period) is clipped and crossed by 1.9 periods, which read like twice its
    # frequency (5.8 kHz), near node-6's 5691 Hz, also in the frame. The reading must
    # not name node-1's disk node-6 (once, the bloom-aware fit moved the wrong reading
    # onto node-6's frequency and named it). Whatever node-1 reads, node-6 keeps its name.
    gray, camera, nodes, truth = hard_frame(760934, 183)
    result = process_frame(gray, camera, nodes, get_detector("blob"))
    node_1, node_6 = detection_of(result, truth["node-1"]), detection_of(result, truth["node-6"])
    assert node_6.node == "node-6"
    assert node_6.fingerprint.frequency_hz == pytest.approx(5691.0, rel=0.005)
    assert node_1.node in (None, "node-1")
    assert [d.node for d in result.detections].count("node-6") == 1


def test_the_sensor_model_must_explain_a_just_clipped_sine_clearly_better_than_the_harmonics(monkeypatch):
    # Hard set 161880, frame 378: node-5, a sine of 7786 Hz (5.211 rows a period,
    # 24.6 µs rows), is only 1.5 times over full scale. Three harmonics still describe
    # its profile and read it within 0.2 %; the bloom-aware model's fit, not clearly
    # better, reads it 1.3 % fast, and is left out.
    gray, camera, nodes, truth = hard_frame(161880, 378)

    def node_5_error() -> float:
        det = detection_of(process_frame(gray, camera, nodes, get_detector("blob")), truth["node-5"])
        assert det.node == "node-5"
        return det.fingerprint.frequency_hz / truth["node-5"]["fingerprint"]["frequency_hz"] - 1.0

    assert abs(node_5_error()) < 0.003
    monkeypatch.setattr(fingerprint, "BLOOM_FIT_MAX_RESIDUAL_SHARE", math.inf)
    assert abs(node_5_error()) > 0.01


# Recorded on hard seed 612002 (frame 375): a PWM of 4116 Hz (7.796 rows a period,
# 31.2 µs rows) 2.5 times over full scale, its dips a row or two wide. Three harmonics
# read the period 2 % long; the model's fit explains 0.976 of the profile and reads it
# 0.2 % short.
NARROW_DIPS = [
    252.000, 252.000, 252.000, 72.176, 240.833, 252.000, 252.000, 252.000, 252.000, 252.000, 252.000, 81.417,
    252.000, 252.000, 252.000, 252.000, 252.000, 252.000, 251.920, 102.400, 252.000, 252.000, 252.000, 252.000,
    252.000, 252.000, 206.870, 155.545, 252.000, 252.000, 252.000, 252.000, 252.000, 252.000, 106.500, 132.583,
]  # fmt: skip


# Recorded on hard seed 613004 (frame 155): a PWM of 3519 Hz (5.716 rows a period,
# 49.7 µs rows) 3.5 times over full scale on a node 10 px in radius. Three harmonics
# read the period 5.5 % long; the model's fit, 5.1 % away from them, 0.1 % long.
SMALL_CLIPPED = [
    78.250, 15.400, 18.917, 70.333, 253.231, 250.714, 21.571, 17.929, 21.714,
    191.929, 250.214, 251.857, 17.214, 15.833, 19.833, 248.636, 250.600, 124.000,
]  # fmt: skip


@pytest.mark.parametrize(
    ("recorded", "args", "period", "setting"),
    [
        # Its fit is taken from an explained share of 0.97, not 0.98.
        pytest.param(
            NARROW_DIPS,
            (7.9533, 2.0392, 81.4167, 252.0, 17.6544, 19.421, 14825.02),
            7.7958,
            ("BLOOM_FIT_MIN_R2", 0.98),
            id="explaining 0.976",
        ),
        # It may move the harmonic period by 7 %, not only 5 %.
        pytest.param(
            SMALL_CLIPPED,
            (6.0294, 1.9171, 15.4, 251.8571, 8.2934, 10.0702, 11280.1),
            5.7158,
            ("BLOOM_FIT_MAX_SHIFT", 0.05),
            id="5.1 % from the harmonics",
        ),
    ],
)
def test_the_sensor_model_reads_a_recorded_clipped_profile(monkeypatch, recorded, args, period, setting):
    # args: the harmonic period, exposure, lo, hi, centre and radius (rows), and the
    # harmonic fit's residual over the profile.
    prof = np.array(recorded)
    args = (prof, *args[:-1], args[-1] / prof.size)
    assert fingerprint._bloomed_period(*args) == pytest.approx(period, rel=0.005)
    monkeypatch.setattr(fingerprint, *setting)
    assert fingerprint._bloomed_period(*args) == args[1]  # the harmonic period stands


def test_no_charge_spills_into_the_model_from_rows_beyond_the_frame_s_edge(monkeypatch):
    # 2600 Hz, 20 µs rows (19 rows a period), 11 times over full scale, on a node 25 px
    # in radius whose centre is 22 rows below the frame's top edge: no pixel above that
    # edge collects charge to spill down. The sensor model, told where the frame ends,
    # reads it within 0.5 %; drawing the excess of the rows beyond (as if the frame went
    # on), 6 % off.
    node = NodeLight("A", 0.0, -0.435, "pwm", 2600.0, 0.6)
    cam = frames.camera(row_time_us=20.0, exposure_us=60.0)
    optics = Optics(halo_fraction=0.01, jpeg_quality=None, background_dn=10.0, read_noise_dn=1.0, bloom=0.3)
    image, _, _ = frames.render(
        [frames.node_source(node, phase=0.6, radius_m=0.05)], cam=cam, level=2400.0, optics=optics
    )
    (det,) = get_detector("blob").detect(image)
    assert det.cy - det.radius < 0  # cut by the top edge
    r = read_stripes(image[:, :, 1], det, cam.resolved(640, 480))
    assert r.fingerprint is not None and r.fingerprint.frequency_hz == pytest.approx(2600.0, rel=0.005), r
    whole = fingerprint._bloomed_period
    monkeypatch.setattr(fingerprint, "_bloomed_period", lambda *args: whole(*args[:8]))  # no sensor rows
    off = read_stripes(image[:, :, 1], det, cam.resolved(640, 480))
    assert off.fingerprint is not None and abs(off.fingerprint.frequency_hz / 2600.0 - 1.0) > 0.01, off


# Recorded on hard seed 616003 (frame 365): a PWM of 4363 Hz and 70 % duty (4.959 rows
# a period, 46.2 µs rows) 1.4 times over full scale, its dips a row wide. Near a period
# of 5 rows the 2nd harmonic of twice the frequency folds onto the fundamental, and the
# periodogram's peak is that octave.
FIVE_ROWS = [
    246.6, 247.7, 246.9, 45.2, 208.5, 250.7, 243.4, 249.5, 35.5, 229.1, 248.4, 247.1, 247.8, 37.8, 238.8,
    249.9, 244.1, 248.6, 34.0, 247.7, 247.8, 247.3, 248.8, 34.5, 248.2, 247.5, 247.3, 248.3, 35.2, 249.3,
    247.5, 247.8, 247.7, 34.7, 246.7, 248.0, 244.7, 249.7, 30.3, 251.0, 240.3, 250.3, 244.7, 38.8, 244.2,
    249.6, 246.3, 236.2, 35.6, 247.3, 247.1, 250.2, 217.4, 39.2, 244.8, 246.9, 249.0, 205.8, 45.2, 248.0,
]  # fmt: skip


def test_a_long_profile_is_not_read_an_octave_up_where_the_rows_fold_a_harmonic():
    prof = np.array(FIVE_ROWS)
    n = prof.size
    basis = quadratic_basis(n)
    _, _, y = levels_and_detrended(prof, int(0.05 * (n - 1)), int(round(0.95 * (n - 1))), basis)
    size = 1 << int(math.ceil(math.log2(8 * n)))
    spectrum = np.fft.rfft(y, size)
    peak = harmonic_peak(spectrum, n, size, True)
    assert peak == pytest.approx(2.0 / 4.959, rel=0.01)  # twice the frequency
    search = (True, REFINE_OFFSETS, 1.6, fingerprint.OCTAVE_MIN_PERIODS)
    f, *_, refined = stripe_period(y, *search, fingerprint.OCTAVE_RESIDUAL_SHARE, 0.45)
    assert refined and f == pytest.approx(1.0 / 4.959, rel=0.01)
    # Without the octave check, the refined peak: an octave up.
    f, *_ = stripe_period(y, *search, 0.0, 0.45)
    assert f == refine_frequency(y, basis, peak, REFINE_OFFSETS, True)[0]


def test_a_period_of_2_1_rows_is_read_above_the_peak_search_s_limit(monkeypatch):
    # 23 810 Hz with 20 µs rows: 0.476 cycles a row, above the periodogram's 0.45; the
    # peak is at a frequency whose 2nd harmonic the rows fold onto it (45 % low).
    node = NodeLight("A", 0.0, 0.0, "pwm", 1e6 / (2.1 * 20.0), 0.4)
    frame = dict(row_time_us=20.0, exposure_us=25.0, level=470.0, radius_m=0.075, phase=0.1)
    _read_within_and_off_without(monkeypatch, ("OCTAVE_RESIDUAL_SHARE", 0.0), node, 0.005, **frame)


@pytest.mark.parametrize("frequency", [5000.0, 8000.0, 11000.0])
def test_a_sine_is_not_read_at_half_its_frequency_on_a_long_profile(monkeypatch, frequency):
    # Fitted at half its frequency a sine leaves about as much as at its own (its 2nd
    # harmonic is the sine): the octave check leaves it, as it would not if any octave
    # leaving up to 3 times the residual were taken.
    node = NodeLight("A", 0.0, 0.0, "sin", frequency, 0.5)
    frame = dict(row_time_us=20.0, exposure_us=30.0, level=200.0, radius_m=0.08)
    r, lax = _with_and_without(monkeypatch, ("OCTAVE_RESIDUAL_SHARE", 3.0), node, **frame)
    assert r.periods >= fingerprint.OCTAVE_MIN_PERIODS
    assert r.fingerprint is not None and r.fingerprint.frequency_hz == pytest.approx(frequency, rel=0.005), r
    assert lax.fingerprint is not None and lax.fingerprint.frequency_hz == pytest.approx(0.5 * frequency, rel=0.01)


def _clipped_node_with_halo(frequency: float, halo_fraction: float):
    """A PWM node 1500 DN fully on (some 6 times full scale), 30 px in radius, with
    20 µs rows and a 60 µs exposure, whose halo holds ``halo_fraction`` of its light:
    the green channel and its detection."""
    cam = frames.camera(row_time_us=20.0, exposure_us=60.0)
    optics = Optics(
        halo_fraction=halo_fraction, halo_sigma_rel=0.7, jpeg_quality=None, background_dn=10.0, read_noise_dn=1.0
    )
    node = frames.node_source(NodeLight("A", 0.0, 0.0, "pwm", frequency, 0.3), radius_m=0.06)
    image, _, _ = frames.render([node], cam=cam, level=1500.0, optics=optics)
    (det,) = get_detector("blob").detect(image)
    return image[:, :, 1], det


@pytest.mark.parametrize("frequency", [3000.0, 4000.0, 5000.0])
def test_a_clipped_node_s_halo_shows_its_period_below_full_scale(frequency):
    gray, det = _clipped_node_with_halo(frequency, 0.08)
    period = 1e6 / (frequency * 20.0)
    prof = fingerprint.halo_profile(gray, det.cx, det.cy, det.radius)
    assert gray.max() == 255 and prof.max() < fingerprint.SATURATED_DN
    # From a start 3 % off, as a chord's reading may be, to within 0.5 %.
    assert fingerprint._halo_period(gray, det, 1.03 * period, 3.0) == pytest.approx(period, rel=0.005)


def test_a_faint_halo_is_not_read():
    gray, det = _clipped_node_with_halo(4000.0, 0.003)
    assert fingerprint.halo_profile(gray, det.cx, det.cy, det.radius).std() < fingerprint.HALO_MIN_SWING
    assert fingerprint._halo_period(gray, det, 12.5, 3.0) is None


def test_a_halo_of_fewer_than_three_periods_is_not_read(monkeypatch):
    # 1500 Hz: 33 rows a period, 1.7 periods in the halo's 56 rows.
    gray, det = _clipped_node_with_halo(1500.0, 0.08)
    assert fingerprint._halo_period(gray, det, 33.3, 3.0) is None
    monkeypatch.setattr(fingerprint, "HALO_MIN_PERIODS", 1.0)
    assert fingerprint._halo_period(gray, det, 33.3, 3.0) is not None


def test_a_hard_frame_s_clipped_node_is_read_within_1_percent_with_its_halo(monkeypatch):
    # Hard set 404344, frame 1500 (1 280 × 720, JPEG 75): node-4, 3.2 times over full
    # scale, 3.45 periods across; the chord alone reads it 1.06 % slow, and with its
    # halo's reading (5.6 % of its light, 6 DN of swing) 0.46 % slow.
    gray, camera, nodes, objects = hard_frame(404344, 1500)
    truth = objects["node-4"]["fingerprint"]["frequency_hz"]

    def node_4_error() -> float:
        result = process_frame(gray, camera, nodes, get_detector("blob"))
        (det,) = [d for d in result.detections if d.node == "node-4"]
        return det.fingerprint.frequency_hz / truth - 1.0

    assert abs(node_4_error()) < 0.006
    monkeypatch.setattr(fingerprint, "HALO_MAX_PERIODS", 0.0)
    assert abs(node_4_error()) > 0.01
