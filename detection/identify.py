"""Which detection is which node: a one-to-one assignment by fingerprint.

Each (detection, node) pair costs the squared distance of the measured fingerprint
from the node's applied light in units of the tolerances (frequency relative,
duty absolute, modulation a fixed penalty); pairs outside tolerance cannot be
matched. ``scipy.optimize.linear_sum_assignment`` then picks the cheapest
one-to-one assignment, so two detections never claim one node.

A detection that kept its stripe profile (a photograph's, see
:func:`detection.fingerprint.read_photo_stripes`) is named instead by how well each
candidate light explains that profile (:func:`explained_by`: the share of its swing
a light's fundamental and harmonics, at the light's period in rows given the row
time, account for, harmonics the exposure averages away left out). The best
candidate names it when it explains enough and clearly more than the runner-up; when
two explain it about equally well it stays unknown, with the margin
(``extra["identity"]``). The free frequency reading, which a glow's few periods can
put a few per cent off, does not decide: the known lights do.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from detection.camera import Camera
from detection.detectors.base import Detection
from detection.fingerprint import harmonic_shares
from detection.lights import Fingerprint, NodeLight

FORBIDDEN = 1e6
# Naming by known lights: the best candidate must explain this share of the profile's
# swing, and this much more of it than the second best (else "unknown", margin kept).
MIN_EXPLAINED = 0.3
MIN_MARGIN = 0.1
HARMONICS = 3  # fundamental and two harmonics fitted at a candidate's period
HARMONIC_WEIGHT = 0.5  # what the harmonics add to the fundamental's share counts this much
# A harmonic the exposure averages to below this share of its amplitude is left out
# (it cannot show, and fitting it would only fit noise).
MIN_HARMONIC_GAIN = 0.1
# A light's clock and the row time are each known to a few tenths of a per cent: a
# candidate is fitted at the best of these relative offsets from its frequency.
FREQUENCY_SLACK = np.linspace(-0.01, 0.01, 5)


@dataclass(frozen=True)
class Tolerance:
    """How far a measured fingerprint may be from a node's applied light."""

    frequency_rel: float = 0.05
    duty_abs: float = 0.15
    modulation_penalty: float = 0.5  # a PWM read as a sine (or back) costs, but is allowed


DEFAULT_TOLERANCE = Tolerance()


def pair_cost(
    fp: Fingerprint,
    node: NodeLight,
    tol: Tolerance | None = None,
    duty_range: tuple[float, float] | None = None,
) -> float:
    """Cost of calling ``fp`` the node ``node``; ``FORBIDDEN`` outside tolerance.

    ``duty_range``: the duties the stripes allow when the exposure blurred the
    duty into a bound (see :func:`detection.fingerprint.read_stripes`); a node's
    duty inside it costs nothing, outside it is measured from the range.
    """
    tol = tol or DEFAULT_TOLERANCE
    df = abs(fp.frequency_hz - node.frequency_hz) / max(node.frequency_hz, 1e-9)
    if df > tol.frequency_rel:
        return FORBIDDEN
    cost = (df / tol.frequency_rel) ** 2
    if fp.modulation != node.modulation:
        cost += tol.modulation_penalty
    elif node.modulation == "pwm":
        if duty_range is not None:
            lo, hi = duty_range
            dd = max(0.0, lo - node.duty_cycle, node.duty_cycle - hi)
        else:
            dd = abs(fp.duty_cycle - node.duty_cycle)
        if dd > tol.duty_abs:
            return FORBIDDEN
        cost += (dd / tol.duty_abs) ** 2
    return cost


def explained_by(
    profile: np.ndarray, frequency_hz: float, row_time_us: float, exposure_us: float | None = None
) -> float:
    """How well (0–1) a light blinking at ``frequency_hz`` explains a stripe profile's
    swing (one value a sensor row): the share of its variance the light's fundamental
    explains (a least-squares sine at that period in rows, over a linear trend), plus
    HARMONIC_WEIGHT of the share its harmonics add (each the exposure would average
    away left out), at the best of FREQUENCY_SLACK's offsets.

    Harmonics count less than the fundamental: a light at half the frequency has the
    true light's fundamental among its harmonics, and would explain its stripes as well."""
    return float(explained_by_lights(profile, [frequency_hz], row_time_us, exposure_us)[0])


def explained_by_lights(
    profile: np.ndarray, frequencies_hz, row_time_us: float, exposure_us: float | None = None
) -> np.ndarray:
    """:func:`explained_by` for each of the lights' frequencies, in two batched fits."""
    y = np.asarray(profile, dtype=float)
    hz = np.asarray(frequencies_hz, dtype=float)
    if y.size < 8 or row_time_us <= 0 or hz.size == 0:
        return np.zeros(hz.size)
    grid = (hz[:, None] * (1.0 + FREQUENCY_SLACK)[None, :]).ravel()  # lights × offsets, Hz
    fs = grid * row_time_us * 1e-6  # cycles a row
    keep = np.ones((grid.size, HARMONICS), bool)
    if exposure_us:
        # Harmonics the exposure averages away cannot show: fitting them would fit noise.
        for k in range(2, HARMONICS + 1):
            keep[:, k - 1] = np.abs(np.sinc(k * grid * exposure_us * 1e-6)) >= MIN_HARMONIC_GAIN
    fundamental = harmonic_shares(y, fs, 1)
    with_harmonics = harmonic_shares(y, fs, HARMONICS, keep=keep)
    score = fundamental + HARMONIC_WEIGHT * np.maximum(0.0, with_harmonics - fundamental)
    return score.reshape(hz.size, FREQUENCY_SLACK.size).max(axis=1)


def name_by_profile(det: Detection, nodes: list[NodeLight], camera: Camera) -> list[float]:
    """Each node's share of the detection's profile explained; records the verdict in
    ``det.extra["identity"]`` (best, runner-up, margin, or why unknown)."""
    profile = det.extra["stripe_profile"]
    shares = explained_by_lights(profile, [n.frequency_hz for n in nodes], camera.row_time_us, camera.exposure_us)
    order = np.argsort(shares)[::-1]
    best = int(order[0])
    second = float(shares[order[1]]) if len(nodes) > 1 else 0.0
    margin = float(shares[best]) - second
    verdict = {"best": nodes[best].name, "explained": round(float(shares[best]), 3), "margin": round(margin, 3)}
    if shares[best] < MIN_EXPLAINED:
        verdict["unknown"] = "no known light explains its stripes"
    elif margin < MIN_MARGIN:
        verdict["unknown"] = f"{nodes[best].name} and {nodes[int(order[1])].name} explain it equally well"
    det.extra["identity"] = verdict
    return shares


def identify(
    detections: list[Detection], nodes: list[NodeLight], tol: Tolerance | None = None, camera: Camera | None = None
) -> None:
    """Set ``node`` on every detection matched within tolerance (others stay None).

    With the camera's row time, a detection that kept its stripe profile is named by
    the known lights that explain it (:func:`name_by_profile`), one-to-one."""
    tol = tol or DEFAULT_TOLERANCE
    for d in detections:
        d.node = None
    by_profile = []
    if camera is not None and camera.row_time_us and nodes:
        by_profile = [i for i, d in enumerate(detections) if d.extra.get("stripe_profile") is not None]
    if by_profile:
        cost = []
        for i in by_profile:
            shares = name_by_profile(detections[i], nodes, camera)
            verdict = detections[i].extra["identity"]
            # Only its best light may name it; two detections best explained by one light share it by the fit.
            cost.append(
                [1.0 - s if "unknown" not in verdict and n.name == verdict["best"] else FORBIDDEN
                 for s, n in zip(shares, nodes, strict=True)]
            )  # fmt: skip
        rows, cols = linear_sum_assignment(np.array(cost))
        for r, j in zip(rows.tolist(), cols.tolist(), strict=True):
            if cost[r][j] < FORBIDDEN:
                detections[by_profile[r]].node = nodes[j].name
    readable = [i for i, d in enumerate(detections) if d.fingerprint is not None and i not in by_profile]
    if not readable or not nodes:
        return
    cost = [
        [pair_cost(detections[i].fingerprint, node, tol, detections[i].extra.get("duty_range")) for node in nodes]
        for i in readable
    ]
    matches = [(r, j) for r, row in enumerate(cost) for j, c in enumerate(row) if c < FORBIDDEN]
    if len({r for r, _ in matches}) == len(matches) == len({j for _, j in matches}):
        # No detection within tolerance of two nodes, no node of two detections: every
        # allowed pair is in the cheapest assignment (leaving one out costs FORBIDDEN),
        # which SciPy's call, some 20 µs, would only confirm.
        pairs = matches
    else:
        rows, cols = linear_sum_assignment(np.array(cost))
        pairs = [(r, j) for r, j in zip(rows.tolist(), cols.tolist(), strict=True) if cost[r][j] < FORBIDDEN]
    for r, j in pairs:
        detections[readable[r]].node = nodes[j].name
