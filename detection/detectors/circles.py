"""Circles through rim points: robust fits of many point sets at once, and the
share of a disk inside the frame.

A node's outline is a circle (the camera looks straight up through a
distortion-free lens), and its rim points come from rows cut by stripes or the
frame edge, so the fit must recover a whole circle from a partial, sometimes
outlier-ridden outline: an algebraic (Kåsa) start, then, unless every outline
is already clean, a robust Gauss–Newton step on the geometric distance. All the
candidates of a frame are fitted in one vectorised pass, since a Python loop per
candidate would cost more than the arithmetic.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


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
    ys = np.arange(max(0, int(cy - r)), min(h, int(cy + r) + 1)) + 0.5
    half = np.sqrt(np.maximum(r * r - (ys - cy) ** 2, 0.0))
    return float(np.maximum(np.minimum(cx + half, w) - np.maximum(cx - half, 0.0), 0.0).sum())


def _solve_symmetric3(a, b, c, d, e, f, v0, v1, v2) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Solve the symmetric systems ``[[a, b, c], [b, d, e], [c, e, f]] @ x = v`` given
    element-wise (arrays, one system per element) by the adjugate; also returns
    where a system is regular. Closed form: a batched LAPACK call costs more at
    this size, and a singular system would fail the whole batch."""
    adj00, adj01, adj02 = d * f - e * e, c * e - b * f, b * e - c * d
    adj11, adj12, adj22 = a * f - c * c, b * c - a * e, a * d - b * b
    det = a * adj00 + b * adj01 + c * adj02
    regular = np.abs(det) >= 1e-12
    inv = 1.0 / np.where(regular, det, 1.0)
    x = (adj00 * v0 + adj01 * v1 + adj02 * v2) * inv
    y = (adj01 * v0 + adj11 * v1 + adj12 * v2) * inv
    z = (adj02 * v0 + adj12 * v1 + adj22 * v2) * inv
    return x, y, z, regular


def fit_circles(xs: np.ndarray, ys: np.ndarray, group: np.ndarray, count: int, iterations: int = 1) -> list[Fit | None]:
    """Robust circles through ``count`` groups of points at once (``group[i]`` names
    point i's group): Kåsa start, then ``iterations`` IRLS Gauss–Newton steps on the
    geometric distance with Tukey weights. On the bench presets a second step found
    no more nodes and let more fixtures pass as circles, so one is the default.

    Per-group sums are taken several at a time by one ``np.add.reduceat`` over the
    points sorted by group, since the arithmetic on a few hundred points costs
    less than the calls that do it.
    """
    if xs.size == 0:
        return [None] * count
    if (group[1:] < group[:-1]).any():
        order = np.argsort(group, kind="stable")
        xs, ys, group = xs[order], ys[order], group[order]
    sizes = np.bincount(group, minlength=count)
    starts = np.cumsum(sizes) - sizes
    present = np.flatnonzero(sizes)

    everyone = present.size == count
    firsts = starts[present]

    def gsums(*values: np.ndarray) -> np.ndarray:
        """Each of ``values`` summed per group: an array (len(values), count)."""
        sums = np.add.reduceat(np.array(values), firsts, axis=1)
        if everyone:
            return sums
        out = np.zeros((len(values), count))
        out[:, present] = sums
        return out

    safe = np.maximum(sizes, 1)
    mean = gsums(xs, ys) / safe  # (2, count)
    p = np.array([xs, ys]) - mean[:, group]  # points about their group's centroid
    x, y = p
    z = x * x + y * y
    # Kåsa: z = 2a·x + 2b·y + c by least squares; about the group's centroid
    # Σx = Σy = 0, so c is the mean of z and (a, b) solve a 2×2 system.
    sxx, sxy, syy, sxz, syz, sz = gsums(x * x, x * y, y * y, x * z, y * z, z)
    det = sxx * syy - sxy * sxy
    ok = (sizes >= 5) & (np.abs(det) >= 1e-12)
    inv = 0.5 / np.where(ok, det, 1.0)
    centre = np.array([(syy * sxz - sxy * syz) * inv, (sxx * syz - sxy * sxz) * inv])
    r2 = sz / safe + (centre * centre).sum(axis=0)
    ok &= np.isfinite(r2) & (r2 > 0)
    r = np.sqrt(np.where(ok, r2, 1.0))
    middle = np.minimum(starts + sizes // 2, xs.size - 1)
    for it in range(iterations):
        offset = p - centre[:, group]
        d = np.sqrt((offset * offset).sum(axis=0)) + 1e-9
        res = d - r[group]
        absres = np.abs(res)
        if it == 0:
            # Clean outlines everywhere (under 3 % of points off by more than a pixel or
            # 3 % of the radius): the algebraic fit is already the geometric one.
            (off,) = gsums((absres > np.maximum(1.0, 0.03 * r)[group]).astype(np.float64))
            if bool((off[ok] <= 0.03 * sizes[ok]).all()):
                break
        # Per-group median of |res|: sort within groups (one sort of |res| offset by
        # group, as the points are sorted by group), take the middle element.
        span = float(absres.max()) + 1.0
        med = np.sort(absres + group * span)[middle] - group[middle] * span
        c = 4.685 * np.maximum(0.5, 1.4826 * med)[group]
        u = res / c
        w = np.where(absres < c, (1.0 - u * u) ** 2, 0.0)
        # Gauss–Newton on the distance d - r, whose gradient is (j, -1), j = -offset/d.
        j = offset / -d
        wj = w * j
        wjx, wjy = wj
        sxx, sxy, syy, sx, sy, sw, bx, by, br = gsums(
            wjx * j[0], wjx * j[1], wjy * j[1], wjx, wjy, w, wjx * res, wjy * res, w * res
        )
        step_x, step_y, step_r, regular = _solve_symmetric3(sxx, sxy, -sx, syy, -sy, sw, -bx, -by, br)
        moving = ok & regular
        step = np.where(moving, np.array([step_x, step_y, step_r]), 0.0)
        centre = centre + step[:2]
        r = r + step[2]
        ok &= np.isfinite(r) & (r > 0)
        r = np.where(ok, r, 1.0)
        if float(np.abs(step).max()) < 1e-3:
            break
    offset = p - centre[:, group]
    res = np.sqrt((offset * offset).sum(axis=0)) - r[group]
    inl = np.abs(res) < np.maximum(1.5, 0.06 * r)[group]
    n_in, sq = gsums(inl.astype(np.float64), np.where(inl, res * res, 0.0))
    (cx, cy), (mx, my) = centre, mean
    fits: list[Fit | None] = []
    for k in range(count):
        if not ok[k] or n_in[k] == 0:
            fits.append(None)
            continue
        rms = math.sqrt(sq[k] / n_in[k])
        fits.append(
            Fit(float(cx[k] + mx[k]), float(cy[k] + my[k]), float(r[k]), rms, float(n_in[k] / sizes[k]), int(sizes[k]))
        )
    return fits


def fit_circle(xs: np.ndarray, ys: np.ndarray) -> Fit | None:
    """Robust circle through one set of points (see :func:`fit_circles`)."""
    if xs.size < 5:
        return None
    return fit_circles(np.asarray(xs, float), np.asarray(ys, float), np.zeros(xs.size, dtype=np.intp), 1)[0]
