"""The blob detector's one pass over the whole frame, at reduced resolution.

Everything here touches every pixel, so it runs on a shrunk copy of the frame, in
compiled passes (:mod:`~detection.detectors.kernels`): a colour frame's green
samples averaged 2×2 in place, further 2×2 halvings where the frame is large (a
gray frame's two in one pass; OpenCV's ``INTER_AREA`` for other sizes), then, in
one call, the noise estimate's histogram, block statistics by further halving,
threshold, vertical closing and labelling by runs (the mask is a few per cent
ones). On a 640×480 frame the whole pass is two compiled calls, where eight
OpenCV calls and a strided copy used to cost more than their arithmetic. What it
returns (the labelled regions standing out of the ceiling) is all the detector
reads at full resolution, and only inside those regions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from detection.detectors import kernels
from detection.detectors.base import LazyGray
from detection.detectors.kernels import quarter_means

BACKGROUND_BLOCK_PX = 32  # frame pixels per cell of the ceiling map
NOISE_ROW_STEP = 6  # the pixel noise is read on every this-many rows of the shrunk frame


@dataclass
class CoarseMap:
    """The shrunk frame, its ceiling level and the regions standing out of it."""

    scale: int  # frame pixels per pixel of the shrunk frame (which may average fewer)
    excess: np.ndarray  # the shrunk frame's level above the ceiling (uint8, saturating at 0)
    noise: float  # pixel noise of the full-resolution frame, DN
    ceiling: np.ndarray  # ceiling level of blocks of the shrunk frame (uint8), see ceiling_map
    background: float  # mean ceiling level
    peak: float  # highest level above the ceiling, DN


def candidate_scale(w: int, h: int) -> int:
    """Frame pixels per pixel of the image candidates are found on: a power of two.

    Full resolution for small frames; a quarter from 0.3 MP (labelling and the
    other whole-frame steps then cost a sixteenth, and a node of radius 8 px still
    covers a dozen pixels of it); on large frames the power of two that leaves
    about half a megapixel (8 for a 33 MP photograph, where it also averages a
    node's stripes into one component). Rims and stripes are always read at full
    resolution.
    """
    px = w * h
    if px < 300_000:
        return 1
    return max(4, 2 ** round(math.log2(math.sqrt(px / 500_000))))


def halve(image: np.ndarray, times: int) -> np.ndarray:
    """``image`` shrunk ``2**times``-fold by repeated 2×2 means (a gray frame's usual
    two halvings in one compiled pass, :func:`~detection.detectors.kernels.quarter_means`)."""
    h, w = image.shape[:2]
    if times == 2 and image.ndim == 2 and image.dtype == np.uint8 and h % 4 == 0 and w % 4 == 0:
        return quarter_means(image)
    for _ in range(times):
        h, w = image.shape[:2]
        image = cv2.resize(image, (max(1, w // 2), max(1, h // 2)), interpolation=cv2.INTER_AREA)
    return image


def coarse_regions(
    gray: LazyGray, min_contrast: float, low_fraction: float, closing_rows: int
) -> tuple[CoarseMap, tuple[np.ndarray, np.ndarray] | None]:
    """Shrink the frame, measure its noise, ceiling and brightest excess, and label
    the regions standing out of the ceiling: by a margin of at least
    ``min_contrast``, five times the shrunk frame's noise and ``low_fraction`` of the
    brightest excess, closed vertically over ``closing_rows`` frame rows (never under
    3 of the shrunk frame) so thin dark stripes do not split a node.

    The ceiling's level is block means (BACKGROUND_BLOCK_PX, rounded to a power of
    two), the darkest of each 3×3 blocks (so a node lifting its block does not lift
    the map), spread back by nearest neighbour, which is enough: the map only
    offsets a threshold that has a wide margin. Returns the map and the labels and
    stats (as ``cv2.connectedComponentsWithStats`` gives them, but for the
    background's row), or None when nothing stands out by the least margin (one
    compiled call after the shrinking, :func:`~detection.detectors.kernels.coarse_regions`).
    """
    h, w = gray.shape
    scale = candidate_scale(w, h)
    quarter = gray.green_quarter() if scale >= 4 else None
    if quarter is not None:
        small, averaged = halve(quarter, int(math.log2(scale // 4))), scale // 2  # 2×2 samples 2 px apart
    else:
        small, averaged = halve(gray[:, :], int(math.log2(scale))), scale  # gray, or a small colour frame
    sh, sw = small.shape
    block = max(2, BACKGROUND_BLOCK_PX // scale)
    times = max(0, min(round(math.log2(block)), int(math.log2(max(1, min(sh, sw))))))
    noise, ceiling, excess, peak, background, found, labels, stats = kernels.coarse_regions(
        small, times, averaged, scale, min_contrast, low_fraction, max(3, closing_rows // scale), NOISE_ROW_STEP
    )
    return CoarseMap(scale, excess, noise, ceiling, background, peak), (labels, stats) if found else None
