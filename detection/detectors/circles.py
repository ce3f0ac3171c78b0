"""Circles through rim points: robust fits of many point sets at once, and the
share of a disk inside the frame.

A node's outline is a circle (the camera looks straight up through a
distortion-free lens), and its rim points come from rows cut by stripes or the
frame edge, so the fit must recover a whole circle from a partial, sometimes
outlier-ridden outline: an algebraic (Kåsa) start, then, unless every outline
is already clean, a robust Gauss–Newton step on the geometric distance. All the
candidates of a frame are fitted in one call of a compiled kernel
(:func:`~detection.detectors.kernels.fit_circles_grouped`), since a Python loop per
candidate, or the dozens of NumPy calls of a vectorised pass, cost more than the
arithmetic.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from detection.detectors import kernels


@dataclass
class Fit:
    """A fitted circle and how well its points agree with it."""

    cx: float
    cy: float
    r: float
    rms: float  # RMS residual of the inliers, px
    inliers: float  # share of points within tolerance
    n: int


def disk_area_in_frame(cx: float, cy: float, r: float, w: int, h: int) -> float:
    """Area of the disk inside the frame, summed row by row."""
    return kernels.disk_area_rows(float(cx), float(cy), float(r), int(w), int(h))


def fit_circles(xs: np.ndarray, ys: np.ndarray, group: np.ndarray, count: int, iterations: int = 1) -> list[Fit | None]:
    """Robust circles through ``count`` groups of points at once (``group[i]`` names
    point i's group): Kåsa start, then ``iterations`` IRLS Gauss–Newton steps on the
    geometric distance with Tukey weights, taken for every group unless all
    outlines are already clean. On the bench presets a second step found no more
    nodes and let more fixtures pass as circles, so one is the default.
    """
    xs, ys = np.asarray(xs, np.float64), np.asarray(ys, np.float64)
    group = np.asarray(group, np.intp)
    if xs.size and (group[1:] < group[:-1]).any():
        order = np.argsort(group, kind="stable")
        xs, ys, group = xs[order], ys[order], group[order]
    rows, has = kernels.fit_circles_grouped(xs, ys, group, count, iterations)
    return fits_from_rows(rows, has)


def fits_from_rows(rows: np.ndarray, has: np.ndarray) -> list[Fit | None]:
    """The :class:`Fit` objects of :func:`~detection.detectors.kernels.fit_circles_grouped`'s output."""
    return [
        Fit(cx, cy, r, rms, inliers, int(n)) if ok else None
        for (cx, cy, r, rms, inliers, n), ok in zip(rows.tolist(), has.tolist(), strict=True)
    ]


def fit_circle(xs: np.ndarray, ys: np.ndarray) -> Fit | None:
    """Robust circle through one set of points (see :func:`fit_circles`)."""
    if xs.size < 5:
        return None
    return fit_circles(np.asarray(xs, float), np.asarray(ys, float), np.zeros(xs.size, dtype=np.intp), 1)[0]


# Gauss-Newton steps of a circle of known radius: from a fitted circle's centre, a
# few steps settle it to well under a hundredth of a pixel.
KNOWN_RADIUS_STEPS = 5


def fit_circle_of_radius(xs: np.ndarray, ys: np.ndarray, r: float, cx: float, cy: float) -> Fit | None:
    """The circle of radius ``r`` nearest the points (least squares on the geometric
    distance, from the centre ``cx, cy``); inliers and RMS as :func:`fit_circle`'s."""
    if xs.size < 5:
        return None
    for _ in range(KNOWN_RADIUS_STEPS):
        dx, dy = xs - cx, ys - cy
        d = np.hypot(dx, dy) + 1e-9
        res = d - r
        jx, jy = dx / d, dy / d  # minus the residuals' gradient in the centre
        a, b, c = (jx * jx).sum(), (jx * jy).sum(), (jy * jy).sum()
        det = a * c - b * b
        if not abs(det) > 1e-12:
            return None
        u, v = (jx * res).sum(), (jy * res).sum()
        cx, cy = cx + (c * u - b * v) / det, cy + (a * v - b * u) / det
    res = np.hypot(xs - cx, ys - cy) - r
    inside = np.abs(res) < max(1.5, 0.06 * r)
    if not inside.any():
        return None
    return Fit(
        float(cx), float(cy), float(r), float(np.sqrt((res[inside] ** 2).mean())), float(inside.mean()), int(xs.size)
    )
