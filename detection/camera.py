"""The upward camera (docs/camera-model.md).

A ceiling point ``(X, Y)`` seen from a camera at ``(x, y)`` with yaw ``θ``, focal
length ``f`` pixels, principal point ``(cx, cy)`` and the ceiling ``h`` metres above
the lens lands on::

    u = cx + f·( cosθ·(X−x) + sinθ·(Y−y)) / h
    v = cy + f·(−sinθ·(X−x) + cosθ·(Y−y)) / h

i.e. ``(u−cx, v−cy)·h/f = R(−θ)·(P−t)``: a rotation with a known scale, which is
what makes a closed-form rigid fit enough to localise (see :mod:`detection.localise`).
Sensor rows are exposed one after another, one every ``row_time_us``; ``readout_axis``
says which image axis they advance along: ``"y"`` (the default) when the sensor's rows
are the image's rows, ``"x"`` when they are its columns (a phone photograph stored
portrait from a sensor read landscape). The stripes of a blinking light lie across
that axis and are read along it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

READOUT_AXES = ("y", "x")  # image axis the sensor's rows advance along: rows (y) or columns (x)


@dataclass(frozen=True)
class Camera:
    """Intrinsics and timing of one frame. Every field but the focal length may be unknown."""

    focal_px: float | None = None
    cx: float | None = None
    cy: float | None = None
    row_time_us: float | None = None
    height_m: float | None = None
    exposure_us: float | None = None
    readout_axis: str = "y"

    def __post_init__(self) -> None:
        if self.readout_axis is None:  # a stored camera from before the field: rows
            object.__setattr__(self, "readout_axis", "y")
        if self.readout_axis not in READOUT_AXES:
            raise ValueError(f"readout_axis must be one of {', '.join(READOUT_AXES)}, not {self.readout_axis!r}")

    def resolved(self, width: int, height: int) -> Camera:
        """This camera with the principal point defaulted to the frame centre."""
        if self.cx is not None and self.cy is not None:
            return self  # frozen: nothing to copy (a copy costs microseconds a frame)
        return replace(
            self,
            cx=(width - 1) / 2.0 if self.cx is None else self.cx,
            cy=(height - 1) / 2.0 if self.cy is None else self.cy,
        )

    @property
    def can_localise(self) -> bool:
        """True when the geometry needed by the camera model is known."""
        return bool(self.focal_px and self.height_m and self.cx is not None and self.cy is not None)

    def to_dict(self) -> dict:
        return {
            "focal_px": self.focal_px,
            "cx": self.cx,
            "cy": self.cy,
            "row_time_us": self.row_time_us,
            "height_m": self.height_m,
            "exposure_us": self.exposure_us,
            "readout_axis": self.readout_axis,
        }


@dataclass(frozen=True)
class Pose:
    """The camera's position on the floor plane (metres) and yaw (radians)."""

    x: float
    y: float
    yaw: float

    def to_dict(self) -> dict:
        return {"x": self.x, "y": self.y, "yaw": self.yaw}


def wrap_angle(angle: float) -> float:
    """An angle folded into [-π, π)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def pixels_per_metre(camera: Camera) -> float:
    """Pixels a metre of ceiling offset spans: ``f / h`` (docs/camera-model.md)."""
    if not camera.can_localise:
        raise ValueError("the camera needs focal_px, height_m and a principal point")
    return float(camera.focal_px) / float(camera.height_m)


def project(camera: Camera, pose: Pose, X, Y) -> tuple[np.ndarray, np.ndarray]:
    """Pixel coordinates (u, v) of ceiling points (X, Y) — the camera model's formula."""
    k = pixels_per_metre(camera)
    dx = np.asarray(X, dtype=float) - pose.x
    dy = np.asarray(Y, dtype=float) - pose.y
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    return camera.cx + k * (c * dx + s * dy), camera.cy + k * (-s * dx + c * dy)


def pixel_offsets_m(camera: Camera, u, v) -> np.ndarray:
    """Pixels as ceiling offsets in the camera's own frame, ``R(−θ)·(P−t)``, shape (n, 2)."""
    k = pixels_per_metre(camera)
    u = np.asarray(u, dtype=float)
    v = np.asarray(v, dtype=float)
    return np.stack([(u - camera.cx) / k, (v - camera.cy) / k], axis=-1)


def unproject(camera: Camera, pose: Pose, u, v) -> np.ndarray:
    """Ceiling points (X, Y) seen at pixels (u, v) from ``pose``, shape (n, 2)."""
    q = pixel_offsets_m(camera, u, v)
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    rot = np.array([[c, -s], [s, c]])
    return q @ rot.T + np.array([pose.x, pose.y])


def ceiling_footprint_m(camera: Camera, width: int, height: int) -> tuple[float, float]:
    """Width and height (metres) of the ceiling area one frame sees."""
    k = pixels_per_metre(camera)
    return width / k, height / k
