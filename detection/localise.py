"""The camera's pose from identified nodes of known ceiling position.

With the camera model of DESIGN.md a pixel offset from the principal point, times
``h/f``, is the node's ceiling offset rotated by ``−yaw`` — so the pose is the
rigid 2-D transform (rotation + translation, the scale is known) that maps those
offsets onto the nodes' positions: a closed-form Procrustes/Kabsch fit. With
three or more nodes every pair proposes a pose (RANSAC, exhaustively: a frame
holds few nodes) and the pose most nodes agree with wins, so one wrong match is
voted out; with exactly two the pair must at least agree on its length.
"""

from __future__ import annotations

import math
import statistics
from dataclasses import dataclass, field

import numpy as np

from detection.camera import Camera, Pose, pixel_offsets_m, project, project_from_poses
from detection.detectors.base import Detection
from detection.lights import NodeLight


@dataclass
class PoseEstimate:
    """A pose with the RMS reprojection error of the nodes that support it."""

    pose: Pose
    residual_px: float
    inliers: list[str] = field(default_factory=list)
    outliers: list[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        """The ``pose`` object of the ``detect`` JSON contract."""
        return {
            "x": round(self.pose.x, 4),
            "y": round(self.pose.y, 4),
            "yaw": round(self.pose.yaw, 4),
            "residual_px": round(self.residual_px, 3),
        }


def rigid_fit(offsets: np.ndarray, world: np.ndarray) -> Pose:
    """Least-squares yaw and position mapping camera-frame offsets onto world points."""
    qc = offsets - offsets.mean(axis=0)
    wc = world - world.mean(axis=0)
    # Kabsch in 2-D: the angle of Σ q̄ᵢ* · w̄ᵢ as complex numbers.
    s = float(np.sum(qc[:, 0] * wc[:, 1] - qc[:, 1] * wc[:, 0]))
    c = float(np.sum(qc[:, 0] * wc[:, 0] + qc[:, 1] * wc[:, 1]))
    yaw = math.atan2(s, c)
    rot = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
    t = world.mean(axis=0) - rot @ offsets.mean(axis=0)
    return Pose(float(t[0]), float(t[1]), yaw)


def _pair_poses(offsets: np.ndarray, world: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The pose (x, y, yaw arrays) each pair of nodes gives, in the order of
    ``itertools.combinations``: :func:`rigid_fit` of two points in closed form, the
    turn from the pair's camera-frame vector onto its world vector, then the shift
    that lays the pair's midpoints over each other; all pairs in a few array calls
    (a fit and a projection a pair took a dozen small numpy calls each)."""
    i, j = np.triu_indices(len(world), 1)
    dq, dw = offsets[j] - offsets[i], world[j] - world[i]
    yaw = np.arctan2(dq[:, 0] * dw[:, 1] - dq[:, 1] * dw[:, 0], dq[:, 0] * dw[:, 0] + dq[:, 1] * dw[:, 1])
    c, s = np.cos(yaw), np.sin(yaw)
    mq, mw = 0.5 * (offsets[i] + offsets[j]), 0.5 * (world[i] + world[j])
    return mw[:, 0] - (c * mq[:, 0] - s * mq[:, 1]), mw[:, 1] - (s * mq[:, 0] + c * mq[:, 1]), yaw


def _errors(camera: Camera, pose: Pose, world: np.ndarray, pixels: np.ndarray) -> np.ndarray:
    u, v = project(camera, pose, world[:, 0], world[:, 1])
    return np.hypot(u - pixels[:, 0], v - pixels[:, 1])


def localise(
    detections: list[Detection],
    nodes: list[NodeLight],
    camera: Camera,
    inlier_px: float | None = None,
    label_by_pose: bool = True,
) -> PoseEstimate | None:
    """Pose from the identified detections, or None when fewer than two agree.

    An identified detection that disagrees with the winning pose loses its node
    (kept in ``extra["rejected_node"]``); with ``label_by_pose`` an unidentified
    detection lying where the pose puts a still unclaimed node takes its name.
    """
    if not camera.can_localise:
        return None
    by_name = {n.name: n for n in nodes}
    used = [d for d in detections if d.node in by_name]
    if len(used) < 2:
        return None
    world = np.array([[by_name[d.node].x, by_name[d.node].y] for d in used])
    pixels = np.array([[d.cx, d.cy] for d in used])
    offsets = pixel_offsets_m(camera, pixels[:, 0], pixels[:, 1])
    radius = statistics.median(d.radius for d in used)
    tol = inlier_px if inlier_px is not None else max(4.0, 0.35 * radius)

    # Every pair's pose, and how many nodes each puts within ``tol`` of where they are
    # seen: the most wins, then the least error (clipped at ``tol``), then the first pair.
    x, y, yaw = _pair_poses(offsets, world)
    u, v = project_from_poses(camera, x, y, yaw, world[:, 0], world[:, 1])
    err = np.hypot(u - pixels[:, 0], v - pixels[:, 1])
    best = int(np.lexsort((np.minimum(err, tol).sum(axis=1), -(err < tol).sum(axis=1)))[0])
    pose = Pose(float(x[best]), float(y[best]), float(yaw[best]))
    inl = err[best] < tol
    if inl.sum() < 2:
        return None  # two nodes that disagree: one of them is wrong, and nothing says which
    pose = rigid_fit(offsets[inl], world[inl])
    err = _errors(camera, pose, world, pixels)
    inl = err < tol
    if inl.sum() < 2:
        return None
    residual = float(np.sqrt(np.mean(err[inl] ** 2)))
    estimate = PoseEstimate(
        pose,
        residual,
        inliers=[d.node for d, ok in zip(used, inl, strict=True) if ok],
        outliers=[d.node for d, ok in zip(used, inl, strict=True) if not ok],
    )
    for d, ok in zip(used, inl, strict=True):
        if not ok:
            d.extra["rejected_node"] = d.node
            d.node = None
    if label_by_pose:
        _label_by_pose(detections, nodes, camera, pose, tol)
    return estimate


def _label_by_pose(detections, nodes, camera, pose, tol) -> None:
    """Name unidentified detections after the unclaimed node the pose puts under them."""
    claimed = {d.node for d in detections if d.node}
    free = [n for n in nodes if n.name not in claimed]
    if not free:
        return
    world = np.array([[n.x, n.y] for n in free])
    u, v = project(camera, pose, world[:, 0], world[:, 1])
    for d in detections:
        if d.node is not None or "rejected_node" in d.extra:
            continue
        dist = np.hypot(u - d.cx, v - d.cy)
        k = int(np.argmin(dist))
        if dist[k] < tol and free[k].name not in claimed:
            d.node = free[k].name
            d.extra["identified_by"] = "pose"
            claimed.add(d.node)
