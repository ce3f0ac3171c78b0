"""Which detection is which node: a one-to-one assignment by fingerprint.

Each (detection, node) pair costs the squared distance of the measured fingerprint
from the node's applied light in units of the tolerances (frequency relative,
duty absolute, modulation a fixed penalty); pairs outside tolerance cannot be
matched. ``scipy.optimize.linear_sum_assignment`` then picks the cheapest
one-to-one assignment, so two detections never claim one node.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from detection.detectors.base import Detection
from detection.lights import Fingerprint, NodeLight

FORBIDDEN = 1e6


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


def identify(detections: list[Detection], nodes: list[NodeLight], tol: Tolerance | None = None) -> None:
    """Set ``node`` on every detection matched within tolerance (others stay None)."""
    tol = tol or DEFAULT_TOLERANCE
    for d in detections:
        d.node = None
    readable = [i for i, d in enumerate(detections) if d.fingerprint is not None]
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
