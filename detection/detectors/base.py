"""What every detector returns, and small helpers they share."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from detection.lights import Fingerprint


@dataclass
class Detection:
    """A node candidate: its circle in pixels (the centre may lie outside the frame
    for a node cut by the edge), a score in 0–1, and what later steps add."""

    cx: float
    cy: float
    radius: float
    score: float
    bbox: tuple[float, float, float, float]  # x, y, w, h clipped to the frame
    fingerprint: Fingerprint | None = None
    fingerprint_reason: str | None = None  # why the fingerprint is unknown
    node: str | None = None
    extra: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """One entry of the ``detections`` list of the ``detect`` JSON contract."""
        return {
            "bbox": [round(float(v), 1) for v in self.bbox],
            "center": [round(float(self.cx), 2), round(float(self.cy), 2)],
            "radius": round(float(self.radius), 2),
            "score": round(float(self.score), 3),
            "fingerprint": self.fingerprint.to_dict() if self.fingerprint else None,
            "node": self.node,
        }


def clipped_box(cx: float, cy: float, r: float, width: int, height: int) -> tuple[float, float, float, float] | None:
    """The circle's bounding box clipped to the frame, or None if it lies outside."""
    x0, y0 = max(0.0, cx - r), max(0.0, cy - r)
    x1, y1 = min(float(width), cx + r), min(float(height), cy + r)
    if x1 <= x0 or y1 <= y0:
        return None
    return (x0, y0, x1 - x0, y1 - y0)


def make_detection(cx: float, cy: float, r: float, score: float, width: int, height: int, **extra) -> Detection | None:
    box = clipped_box(cx, cy, r, width, height)
    if box is None:
        return None
    return Detection(float(cx), float(cy), float(r), float(score), box, extra=extra)


# Above this many pixels a colour frame's green channel stands in for its luminance:
# a full colour conversion of a 33 MP photograph costs more than all the detection
# after it, and green (59 % of luminance, half of a Bayer sensor's pixels) is what a
# white LED's stripes show best.
GREEN_FOR_GRAY_PX = 8_000_000


def to_gray(image: np.ndarray) -> np.ndarray:
    """An 8-bit single-channel view of a BGR, BGRA or gray frame (the green channel
    of a colour frame larger than ``GREEN_FOR_GRAY_PX``)."""
    if image.ndim == 2:
        gray = image
    elif image.shape[2] == 1:
        gray = image[:, :, 0]
    elif image.shape[0] * image.shape[1] > GREEN_FOR_GRAY_PX and image.dtype == np.uint8:
        gray = cv2.extractChannel(image, 1)
    elif image.shape[2] == 4:
        gray = cv2.cvtColor(image, cv2.COLOR_BGRA2GRAY)
    else:
        gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    if gray.dtype != np.uint8:
        gray = cv2.convertScaleAbs(gray, alpha=255.0 / max(1.0, float(gray.max())))
    return np.ascontiguousarray(gray)


def default_radius_range(width: int, height: int) -> tuple[float, float]:
    """Node radii worth looking for in a frame of this size, in pixels."""
    return 4.0, 0.3 * min(width, height)


def circle_iou(a: Detection, b: Detection) -> float:
    """Overlap of two detections' clipped boxes."""
    ax, ay, aw, ah = a.bbox
    bx, by, bw, bh = b.bbox
    ix = max(0.0, min(ax + aw, bx + bw) - max(ax, bx))
    iy = max(0.0, min(ay + ah, by + bh) - max(ay, by))
    inter = ix * iy
    union = aw * ah + bw * bh - inter
    return inter / union if union > 0 else 0.0


def centre_distance(a: Detection, b: Detection) -> float:
    return math.hypot(a.cx - b.cx, a.cy - b.cy)
