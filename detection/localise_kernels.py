"""Compiled (numba, nopython) kernels of the localisation (:mod:`detection.localise`).

Why compiled: a frame holds a handful of identified nodes, and scoring every
pair's pose, refitting on the agreeing nodes and measuring the reprojection
error was some forty NumPy calls on arrays of a few elements: 0.2-0.4 ms a frame
that localises, against a few microseconds of arithmetic. The maths is that of
the camera model (docs/camera-model.md, :mod:`detection.camera`): a node's pixel offset from the
principal point, times ``h/f``, is its ceiling offset from the camera turned by
``−yaw``. ``cache=True`` keeps the compiled code on disk.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def rigid_fit(offsets, world):
    """The least-squares yaw and position (x, y, yaw) that map camera-frame offsets
    (n × 2, metres) onto world points (n × 2): Kabsch in 2-D, the angle of
    Σ q̄ᵢ* · w̄ᵢ as complex numbers, then the shift that lays the centroids over
    each other."""
    n = offsets.shape[0]
    mqx = mqy = mwx = mwy = 0.0
    for i in range(n):
        mqx += offsets[i, 0]
        mqy += offsets[i, 1]
        mwx += world[i, 0]
        mwy += world[i, 1]
    mqx, mqy, mwx, mwy = mqx / n, mqy / n, mwx / n, mwy / n
    s = c = 0.0
    for i in range(n):
        qx, qy = offsets[i, 0] - mqx, offsets[i, 1] - mqy
        wx, wy = world[i, 0] - mwx, world[i, 1] - mwy
        s += qx * wy - qy * wx
        c += qx * wx + qy * wy
    yaw = math.atan2(s, c)
    cos, sin = math.cos(yaw), math.sin(yaw)
    return mwx - (cos * mqx - sin * mqy), mwy - (sin * mqx + cos * mqy), yaw


@njit(cache=True)
def pair_poses(offsets, world):
    """The pose (x, y, yaw arrays) each pair of nodes gives, in the order of
    ``itertools.combinations``: :func:`rigid_fit` of the two points in closed form
    (the turn from the pair's camera-frame vector onto its world vector, then the
    shift that lays the pair's midpoints over each other)."""
    n = offsets.shape[0]
    pairs = n * (n - 1) // 2
    x, y, yaw = np.empty(pairs), np.empty(pairs), np.empty(pairs)
    p = 0
    for i in range(n):
        for j in range(i + 1, n):
            dqx, dqy = offsets[j, 0] - offsets[i, 0], offsets[j, 1] - offsets[i, 1]
            dwx, dwy = world[j, 0] - world[i, 0], world[j, 1] - world[i, 1]
            a = math.atan2(dqx * dwy - dqy * dwx, dqx * dwx + dqy * dwy)
            c, s = math.cos(a), math.sin(a)
            mqx, mqy = 0.5 * (offsets[i, 0] + offsets[j, 0]), 0.5 * (offsets[i, 1] + offsets[j, 1])
            mwx, mwy = 0.5 * (world[i, 0] + world[j, 0]), 0.5 * (world[i, 1] + world[j, 1])
            x[p], y[p], yaw[p] = mwx - (c * mqx - s * mqy), mwy - (s * mqx + c * mqy), a
            p += 1
    return x, y, yaw


@njit(cache=True)
def _pixel_of(X, Y, x, y, c, s, cx, cy, k):
    """Where the camera at (x, y), its yaw's cosine and sine ``c``, ``s``, sees the
    ceiling point (X, Y): :func:`detection.camera.project`, for one point."""
    dx, dy = X - x, Y - y
    return cx + k * (c * dx + s * dy), cy + k * (-s * dx + c * dy)


@njit(cache=True)
def reprojection_errors(x, y, yaw, world, pixels, cx, cy, k):
    """How far (px) the camera model puts each world point from where it is seen,
    from the pose (x, y, yaw), ``k`` pixels a metre of ceiling offset."""
    c, s = math.cos(yaw), math.sin(yaw)
    err = np.empty(world.shape[0])
    for i in range(world.shape[0]):
        u, v = _pixel_of(world[i, 0], world[i, 1], x, y, c, s, cx, cy, k)
        err[i] = math.hypot(u - pixels[i, 0], v - pixels[i, 1])
    return err


@njit(cache=True)
def robust_pose(pixels, world, cx, cy, k, tol):
    """The camera's pose from nodes seen at ``pixels`` (n × 2) whose ceiling positions
    are ``world`` (n × 2), robust to a wrong match: every pair's pose
    (:func:`pair_poses`) scored by how many nodes it puts within ``tol`` px of where
    they are seen (the most wins, then the least error clipped at ``tol``, then the
    first pair), refitted on those nodes (:func:`rigid_fit`), whose agreement is
    then measured again.

    Returns whether a pose was found (two nodes or more agree), the pose (x, y,
    yaw), which nodes agree with it, and their RMS reprojection error (px)."""
    n = pixels.shape[0]
    offsets = np.empty((n, 2))
    for i in range(n):
        offsets[i, 0], offsets[i, 1] = (pixels[i, 0] - cx) / k, (pixels[i, 1] - cy) / k
    xs, ys, yaws = pair_poses(offsets, world)
    best, best_count, best_sum = -1, -1, np.inf
    for p in range(xs.size):
        err = reprojection_errors(xs[p], ys[p], yaws[p], world, pixels, cx, cy, k)
        count, total = 0, 0.0
        for i in range(n):
            count += err[i] < tol
            total += min(err[i], tol)
        if count > best_count or (count == best_count and total < best_sum):
            best, best_count, best_sum = p, count, total
    agree = reprojection_errors(xs[best], ys[best], yaws[best], world, pixels, cx, cy, k) < tol
    if agree.sum() < 2:  # two nodes that disagree: one of them is wrong, and nothing says which
        return False, 0.0, 0.0, 0.0, agree, 0.0
    x, y, yaw = rigid_fit(offsets[agree], world[agree])
    err = reprojection_errors(x, y, yaw, world, pixels, cx, cy, k)
    agree = err < tol
    if agree.sum() < 2:
        return False, x, y, yaw, agree, 0.0
    return True, x, y, yaw, agree, math.sqrt(np.mean(err[agree] ** 2))


@njit(cache=True)
def nodes_under(x, y, yaw, world, points, cx, cy, k, tol):
    """For each point seen (rows of ``points``, px, in order), the node of ``world``
    (rows: ceiling positions) the pose (x, y, yaw) puts nearest it, when within
    ``tol`` px and not taken by an earlier point; -1 for none."""
    c, s = math.cos(yaw), math.sin(yaw)
    m = world.shape[0]
    u, v = np.empty(m), np.empty(m)
    for j in range(m):
        u[j], v[j] = _pixel_of(world[j, 0], world[j, 1], x, y, c, s, cx, cy, k)
    taken = np.zeros(m, np.bool_)
    out = np.full(points.shape[0], -1, np.intp)
    for i in range(points.shape[0]):
        best, best_d = 0, np.inf
        for j in range(m):
            d = math.hypot(u[j] - points[i, 0], v[j] - points[i, 1])
            if d < best_d:
                best, best_d = j, d
        if best_d < tol and not taken[best]:
            out[i] = best
            taken[best] = True
    return out


def warm_up() -> None:
    """Compile (or load from the on-disk cache) the kernels, on tiny inputs."""
    points = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    robust_pose(points, points, 0.0, 0.0, 1.0, 1.0)
    pair_poses(points, points)
    rigid_fit(points, points)
    nodes_under(0.0, 0.0, 0.0, points, points, 0.0, 0.0, 1.0, 1.0)
