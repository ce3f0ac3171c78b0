"""What every detector returns, and small helpers they share."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from detection.detectors.kernels import green_block_means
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
        """One entry of the ``detections`` list of the ``detect`` JSON contract (with
        ``identity`` where the node was named by the lights explaining its stripes:
        the best light, its share explained, its margin, and why it stayed unknown)."""
        out = {
            "bbox": [round(float(v), 1) for v in self.bbox],
            "center": [round(float(self.cx), 2), round(float(self.cy), 2)],
            "radius": round(float(self.radius), 2),
            "score": round(float(self.score), 3),
            "fingerprint": self.fingerprint.to_dict() if self.fingerprint else None,
            "node": self.node,
        }
        if "identity" in self.extra:
            out["identity"] = self.extra["identity"]
        return out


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


def to_gray(image: np.ndarray | LazyGray) -> np.ndarray:
    """An 8-bit single-channel view of a BGR, BGRA or gray frame (the green channel
    of a colour frame larger than ``GREEN_FOR_GRAY_PX``), or all of a :class:`LazyGray`."""
    if isinstance(image, LazyGray):
        return np.ascontiguousarray(image[:, :])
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


class LazyGray:
    """A frame's gray levels (as :func:`to_gray` gives them), converted only where
    they are read: ``lazy[y0:y1, x0:x1]`` is the gray of that region.

    A detector reads full-resolution levels only inside a few small regions, and
    converting a whole colour frame costs more than all its work there. A gray
    frame, or one that is not 8-bit (whose scaling depends on the whole frame), is
    converted once, up front.
    """

    def __init__(self, image: np.ndarray):
        self.image = image
        self.shape = image.shape[:2]
        colour = image.ndim == 3 and image.shape[2] >= 3 and image.dtype == np.uint8
        self._full = None if colour else to_gray(image)
        self._green = colour and self.shape[0] * self.shape[1] > GREEN_FOR_GRAY_PX

    def __getitem__(self, key: tuple[slice, slice]) -> np.ndarray:
        if self._full is not None:
            return self._full[key]
        region = self.image[key]
        if self._green:
            return np.ascontiguousarray(region[:, :, 1])
        if region.strides[1] != region.itemsize * region.shape[2]:
            region = np.ascontiguousarray(region)  # OpenCV needs each row's pixels side by side
        return cv2.cvtColor(region, cv2.COLOR_BGRA2GRAY if region.shape[2] == 4 else cv2.COLOR_BGR2GRAY)

    @property
    def full(self) -> np.ndarray | None:
        """The whole gray frame where it was converted up front (a gray frame, or one
        that is not 8-bit), for compiled code that reads it in place; else None."""
        return self._full

    def colour(self) -> tuple[np.ndarray, bool] | None:
        """The colour frame (8-bit BGR or BGRA, C-contiguous) and whether its gray is
        its green channel, for compiled code that converts only the pixels it reads
        (as ``self[…]`` would); None for a frame converted up front."""
        if self._full is not None or not self.image.flags.c_contiguous:
            return None
        return self.image, self._green

    def sparse(self, step: int) -> np.ndarray:
        """Levels of every ``step``-th pixel each way, for statistics of the whole frame
        (a colour frame's green channel: a few per cent off its gray)."""
        if self._full is not None:
            return self._full[::step, ::step]
        return self.image[::step, ::step, 1]

    def green_quarter(self) -> np.ndarray | None:
        """A colour frame shrunk to a quarter of its width and height, cheaply: 2×2
        means of the green samples of every other row and column
        (:func:`~detection.detectors.kernels.green_block_means`, read in place). Green
        is 59 % of the luminance, and a tinted white differs from gray by a few per
        cent: enough for a candidate map, from a twelfth of the data a full
        conversion reads. None for a gray frame."""
        if self._full is not None:
            return None
        return green_block_means(self.image)


class without_ipp:  # noqa: N801 (a context manager, named as contextlib's are)
    """OpenCV with Intel IPP switched off for the calling thread, restored after.

    IPP pays off on large images, but its dispatch costs some 10 µs a call to the
    element-wise and morphology functions, far more than their work on the small
    images and regions a detector handles after its one full-frame pass. OpenCV
    keeps the setting per thread, so other callers are not affected. (A class, not
    a generator: entered once a frame, a generator's machinery cost more than the
    two calls it wraps.)
    """

    def __enter__(self) -> None:
        self._was = cv2.ipp.useIPP()
        cv2.ipp.setUseIPP(False)

    def __exit__(self, *exc: object) -> None:
        cv2.ipp.setUseIPP(self._was)


def transposed(det: Detection) -> Detection:
    """The detection of a transposed frame in the frame's own coordinates (x and y swapped)."""
    x, y, w, h = det.bbox
    det.cx, det.cy = det.cy, det.cx
    det.bbox = (y, x, h, w)
    return det


def detect_across_columns(detect, gray: LazyGray) -> list[Detection]:
    """``detect`` (a detector that reads the sensor's rows as image rows) run on a frame
    whose sensor rows are its columns: on the transposed frame, detections swapped back."""
    full = gray.full if gray.full is not None else to_gray(gray)
    return [transposed(d) for d in detect(LazyGray(cv2.transpose(full)))]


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
