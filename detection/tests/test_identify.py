import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from detection.detectors.base import Detection
from detection.identify import FORBIDDEN, Tolerance, identify, pair_cost
from detection.lights import Fingerprint, NodeLight

NODES = [
    NodeLight("A", 0, 0, "pwm", 1000.0, 0.5),
    NodeLight("B", 1, 0, "pwm", 2000.0, 0.3),
    NodeLight("C", 0, 1, "sin", 3000.0, 0.5),
]


def det(fp: Fingerprint | None) -> Detection:
    return Detection(0.0, 0.0, 10.0, 1.0, (0, 0, 20, 20), fingerprint=fp)


def test_it_identifies_three_nodes_by_their_lights():
    dets = [
        det(Fingerprint("sin", 2950.0, 0.5)),
        det(Fingerprint("pwm", 1010.0, 0.52)),
        det(Fingerprint("pwm", 1985.0, 0.33)),
    ]
    identify(dets, NODES)
    assert [d.node for d in dets] == ["C", "A", "B"]


def test_two_detections_never_share_a_node():
    dets = [det(Fingerprint("pwm", 1000.0, 0.5)), det(Fingerprint("pwm", 1030.0, 0.45))]
    identify(dets, NODES)
    assert dets[0].node == "A" and dets[1].node is None


def test_it_rejects_a_match_outside_tolerance():
    dets = [det(Fingerprint("pwm", 1200.0, 0.5)), det(Fingerprint("pwm", 2000.0, 0.7))]
    identify(dets, NODES)
    assert [d.node for d in dets] == [None, None]


def test_a_sine_read_as_pwm_still_matches_but_costs_more():
    node = NODES[2]
    same = pair_cost(Fingerprint("sin", 3000.0, 0.5), node)
    crossed = pair_cost(Fingerprint("pwm", 3000.0, 0.6), node)
    assert same < crossed < FORBIDDEN


def test_a_detection_without_fingerprint_stays_unknown():
    dets = [det(None)]
    identify(dets, NODES, Tolerance())
    assert dets[0].node is None


@pytest.mark.parametrize("seed", range(40))
def test_the_assignment_is_scipys_cheapest_whether_or_not_pairs_compete(seed):
    # Crowded lights (several nodes within tolerance of one reading) and sparse ones
    # (every reading near one node): the names are those of the cheapest assignment.
    rng = np.random.default_rng(seed)
    spread = 0.03 if seed % 2 else 0.5
    nodes = [
        NodeLight(f"n{k}", 0, 0, "pwm", float(1000 * (1 + spread * rng.random())), float(rng.uniform(0.2, 0.8)))
        for k in range(int(rng.integers(1, 7)))
    ]
    readings = [
        Fingerprint("pwm", float(1000 * (1 + spread * rng.random())), float(rng.uniform(0.2, 0.8)))
        for _ in range(int(rng.integers(1, 7)))
    ]
    dets = [det(fp) for fp in readings]
    identify(dets, nodes)
    cost = np.array([[pair_cost(fp, n) for n in nodes] for fp in readings])
    rows, cols = linear_sum_assignment(cost)
    want = [None] * len(dets)
    for r, j in zip(rows, cols, strict=True):
        if cost[r, j] < FORBIDDEN:
            want[r] = nodes[j].name
    assert [d.node for d in dets] == want


def _striped(hz: float, n: int = 200, row_us: float = 21.035, duty: float = 0.5, seed: int = 0) -> np.ndarray:
    rows = np.arange(n)
    wave = ((rows * row_us * 1e-6 * hz) % 1.0 < duty).astype(float)
    return wave - 0.5 + 0.05 * np.random.default_rng(seed).normal(size=n)


def test_a_profile_is_best_explained_by_its_own_light_not_by_the_one_at_half_its_frequency():
    from detection.identify import explained_by

    profile = _striped(4000.0)
    own, half = explained_by(profile, 4000.0, 21.035), explained_by(profile, 2000.0, 21.035)
    assert own > 0.6 and own - half > 0.3  # the 2 kHz light has 4 kHz as a harmonic, which counts less
    assert explained_by(profile, 3000.0, 21.035) < 0.2


def test_a_detection_is_named_by_the_lights_that_explain_its_stripes():
    from detection.camera import Camera
    from detection.identify import identify

    lights = [NodeLight(f"n{f}", 0, 0, "pwm", float(f), 0.5) for f in (2000, 2500, 3000, 3500, 4000)]
    dets = [det(None), det(None)]
    dets[0].extra["stripe_profile"], dets[1].extra["stripe_profile"] = _striped(2500.0), _striped(3500.0, seed=1)
    identify(dets, lights, camera=Camera(row_time_us=21.035))
    assert [d.node for d in dets] == ["n2500", "n3500"]
    assert dets[0].extra["identity"]["best"] == "n2500" and dets[0].extra["identity"]["margin"] > 0.3


def test_two_lights_that_explain_a_profile_equally_well_leave_it_unknown_with_the_margin():
    from detection.camera import Camera
    from detection.identify import MIN_MARGIN, identify

    lights = [NodeLight("a", 0, 0, "pwm", 3000.0, 0.5), NodeLight("b", 1, 0, "pwm", 3030.0, 0.5)]
    d = det(None)
    d.extra["stripe_profile"] = _striped(3015.0, n=80)
    identify([d], lights, camera=Camera(row_time_us=21.035))
    assert d.node is None
    verdict = d.extra["identity"]
    assert verdict["margin"] < MIN_MARGIN and "explain it equally well" in verdict["unknown"]


def test_without_a_row_time_a_profile_names_nothing():
    from detection.identify import identify

    d = det(Fingerprint("pwm", 2000.0, 0.5))
    d.extra["stripe_profile"] = _striped(2000.0)
    identify([d], [NodeLight("n", 0, 0, "pwm", 2000.0, 0.5)])  # no camera: the fingerprint names it
    assert d.node == "n" and "identity" not in d.extra
