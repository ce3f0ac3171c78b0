import json

import cv2
import numpy as np
import pytest

from detection.render import load_dataset, write_dataset
from detection.render.frame import Optics, _sensor
from detection.render.physics import Waveform, row_means, stripe_period_rows
from detection.render.presets import sample_frame
from detection.tests import frames


def test_a_pwm_row_mean_over_whole_periods_is_its_duty_cycle():
    wave = Waveform("pwm", 1000.0, duty=0.3, phase=0.17)
    means = row_means(wave, np.arange(10), t0_s=0.0, row_time_us=20.0, exposure_us=3000.0)
    assert np.allclose(means, 0.3)


def test_a_short_exposure_shows_both_pwm_levels_and_a_long_one_washes_them_out():
    wave = Waveform("pwm", 1000.0, duty=0.5)
    rows = np.arange(200)
    short = row_means(wave, rows, 0.0, 20.0, 50.0)
    long = row_means(wave, rows, 0.0, 20.0, 10_000.0)
    assert np.isclose(short.min(), 0.0) and np.isclose(short.max(), 1.0)
    assert np.ptp(long) < 1e-9


def test_the_stripe_period_is_the_design_formula():
    assert stripe_period_rows(1000.0, 25.0) == 40.0


def test_a_node_cut_by_the_frame_edge_has_its_box_clipped_and_its_circle_kept():
    node = frames.THREE_NODES[0]
    # Camera 0.63 m left of the node: the node's centre is beyond the left edge.
    image, objects, _ = frames.render([frames.node_source(node)], pose=frames.Pose(node.x + 0.64, node.y, 0.0))
    (obj,) = objects
    x, y, w, h = obj["bbox"]
    assert x == 0.0 and 0 < w < 2 * obj["radius"]
    assert obj["center"][0] < 0
    assert 0 < obj["in_frame_fraction"] < 0.5


def test_a_node_dark_in_every_row_it_covers_is_ignored():
    node = frames.THREE_NODES[0]
    # 100 Hz at 20 % duty with a 30 µs row time: the off part spans 267 rows, far
    # more than the node's 50; at this phase the node is dark.
    dark = frames.node_source(frames.NodeLight("A", 0.0, 0.0, "pwm", 100.0, 0.2), phase=0.5)
    _, objects, _ = frames.render([dark], cam=frames.camera(exposure_us=50.0))
    assert objects[0]["visible_fraction"] == 0.0 and objects[0]["ignore"]
    del node


def test_a_dataset_is_a_pure_function_of_its_seed(tmp_path):
    a = write_dataset(tmp_path / "a", 3, seed=7, preset="hard")
    b = write_dataset(tmp_path / "b", 3, seed=7, preset="hard")
    ma, mb = json.loads(a.read_text()), json.loads(b.read_text())
    assert ma == mb
    for rec in ma["frames"]:
        assert (tmp_path / "a" / rec["image"]).read_bytes() == (tmp_path / "b" / rec["image"]).read_bytes()
    manifest, loaded = load_dataset(tmp_path / "a")
    assert manifest["preset"] == "hard" and len(loaded) == 3
    assert loaded[0].camera.row_time_us > 0 and loaded[0].nodes


def test_the_hard_preset_brings_fixtures_reflections_and_both_resolutions():
    rng = np.random.default_rng(123)
    kinds, sizes, nodes = set(), set(), []
    for _ in range(40):
        spec = sample_frame("hard", rng)
        kinds |= {s.kind for s in spec.sources}
        sizes.add((spec.exposure.width, spec.exposure.height))
        nodes.append(len(spec.nodes))
    assert {"node", "fixture", "reflection"} <= kinds
    assert sizes == {(640, 480), (1280, 720)}
    assert min(nodes) >= 3 and max(nodes) <= 8


def test_the_thesis_preset_follows_table_6_1():
    rng = np.random.default_rng(5)
    seen = set()
    for _ in range(60):
        spec = sample_frame("thesis", rng)
        assert [n.name for n in spec.nodes] == ["N1", "N2", "N3"]
        seen.add((tuple(n.frequency_hz for n in spec.nodes), spec.nodes[0].duty_cycle))
    assert ((1000.0, 2000.0, 3000.0), 0.8) in seen and ((100.0, 200.0, 300.0), 0.2) in seen


def test_an_unknown_preset_is_refused():
    with pytest.raises(ValueError, match="unknown preset"):
        sample_frame("easy", np.random.default_rng(0))


def test_no_charge_spills_from_beyond_the_sensor_s_edge():
    # A band of rows 0-4 four times over full scale, dark below, no noise: the charge
    # that row 7 gets is the band's excess spread by the column's Gaussian alone; no
    # mirrored band above the frame's top edge adds to it.
    signal = np.zeros((40, 30), np.float32)
    signal[:5] = 1000.0
    optics = Optics(bloom=0.5, read_noise_dn=0.0, shot_noise_k=0.0)
    out = _sensor(signal, optics, np.random.default_rng(0))
    taps = cv2.getGaussianKernel(21, 2.5, cv2.CV_32F).ravel()  # the 21 taps OpenCV takes for σ 2.5
    spill = sum(taps[10 + 7 - y] * (1000.0 - 255.0) for y in range(5))
    assert out[7, 15] == pytest.approx(0.5 * spill, rel=1e-4)
