"""The camera's pose from identified nodes of known ceiling position.

With the camera model (docs/camera-model.md) a pixel offset from the principal point, times
``h/f``, is the node's ceiling offset rotated by ``−yaw`` — so the pose is the
rigid 2-D transform (rotation + translation, the scale is known) that maps those
offsets onto the nodes' positions: a closed-form Procrustes/Kabsch fit. With
three or more nodes every pair proposes a pose (RANSAC, exhaustively: a frame
holds few nodes) and the pose most nodes agree with wins, so one wrong match is
voted out; with exactly two the pair must at least agree on its length. The
scoring and the fit are one compiled call (:mod:`detection.localise_kernels`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from detection import localise_kernels
from detection.camera import Camera, Pose, pixels_per_metre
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
    """Least-squares yaw and position mapping camera-frame offsets onto world points
    (:func:`~detection.localise_kernels.rigid_fit`)."""
    return Pose(*localise_kernels.rigid_fit(np.asarray(offsets, np.float64), np.asarray(world, np.float64)))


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
    radii = sorted(d.radius for d in used)  # their median (statistics.median's, at a third of its cost)
    half = len(radii) // 2
    radius = radii[half] if len(radii) % 2 else 0.5 * (radii[half - 1] + radii[half])
    tol = inlier_px if inlier_px is not None else max(4.0, 0.35 * radius)
    # Every pair's pose, the one most nodes agree with, refitted on them: one call.
    scale = pixels_per_metre(camera)
    found, x, y, yaw, agree, residual = localise_kernels.robust_pose(
        pixels, world, float(camera.cx), float(camera.cy), scale, float(tol)
    )
    if not found:
        return None
    pose = Pose(float(x), float(y), float(yaw))
    inl = agree.tolist()
    estimate = PoseEstimate(
        pose,
        float(residual),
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
    open_ = [d for d in detections if d.node is None and "rejected_node" not in d.extra]
    if not open_:
        return
    claimed = {d.node for d in detections if d.node}
    free = [n for n in nodes if n.name not in claimed]
    if not free:
        return
    under = localise_kernels.nodes_under(
        pose.x, pose.y, pose.yaw, np.array([[n.x, n.y] for n in free]), np.array([[d.cx, d.cy] for d in open_]),
        float(camera.cx), float(camera.cy), pixels_per_metre(camera), float(tol),
    )  # fmt: skip
    for d, k in zip(open_, under.tolist(), strict=True):
        if k >= 0:
            d.node = free[k].name
            d.extra["identified_by"] = "pose"
