"""The blob detector's one pass over the whole frame, at reduced resolution.

Everything here touches every pixel, so it runs on a shrunk copy of the frame, in
compiled passes (:mod:`~detection.detectors.kernels`): a colour frame's green
samples averaged 2×2 in place, further 2×2 halvings where the frame is large
(OpenCV's ``INTER_AREA`` fast path), the noise estimate's histogram, block
statistics by further halving, then threshold, vertical closing and labelling by
runs (the mask is a few per cent ones). On a 640×480 frame the whole pass is a
few small calls, where eight OpenCV calls and a strided copy used to cost more
than their arithmetic. What it returns (the labelled regions standing out of the
ceiling) is all the detector reads at full resolution, and only inside those
regions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from detection.detectors.base import LazyGray
from detection.detectors.kernels import (
    ceiling_and_excess,
    closed_mask,
    label_runs,
    neighbour_difference_median,
    quarter_means,
)

BACKGROUND_BLOCK_PX = 32  # frame pixels per cell of the ceiling map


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


def pixel_noise(gray: np.ndarray, row_step: int = 6) -> float:
    """Pixel noise (DN) from neighbour differences, blind to smooth background changes:
    the median absolute difference of horizontal neighbours on every ``row_step``-th
    row (one compiled pass, :func:`~detection.detectors.kernels.neighbour_difference_median`)."""
    median = neighbour_difference_median(gray, row_step)
    return max(1.0, 1.4826 * median / math.sqrt(2.0))


def ceiling_map(small: np.ndarray, block: int) -> tuple[np.ndarray, np.ndarray, float, float]:
    """The ceiling's level in blocks of ``small`` (uint8), ``small``'s excess over it
    (saturating at 0), the highest excess and the ceiling's mean: block means
    (``block`` rounded to a power of two), the darkest of each 3×3 blocks (so a node
    lifting its block does not lift the map), spread back over ``small`` by nearest
    neighbour, which is enough: the map only offsets a threshold that has a wide
    margin (:func:`~detection.detectors.kernels.ceiling_and_excess`)."""
    h, w = small.shape
    times = max(0, min(round(math.log2(max(1, block))), int(math.log2(max(1, min(h, w))))))
    return ceiling_and_excess(small, times)


def coarse_map(gray: LazyGray) -> CoarseMap:
    """Shrink the frame and measure its noise, ceiling and brightest excess."""
    h, w = gray.shape
    scale = candidate_scale(w, h)
    quarter = gray.green_quarter() if scale >= 4 else None
    if quarter is not None:
        small, averaged = halve(quarter, int(math.log2(scale // 4))), scale // 2  # 2×2 samples 2 px apart
    else:
        small, averaged = halve(gray[:, :], int(math.log2(scale))), scale  # gray, or a small colour frame
    # A mean of k×k pixels has 1/k of their noise.
    noise = pixel_noise(small) * averaged
    ceiling, excess, peak, background = ceiling_map(small, max(2, BACKGROUND_BLOCK_PX // scale))
    return CoarseMap(scale, excess, noise, ceiling, background, peak)


def regions_above(coarse: CoarseMap, delta: float, closing_rows: int) -> tuple[np.ndarray, np.ndarray]:
    """Labels and stats (as ``cv2.connectedComponentsWithStats`` gives them, but for the
    background's: :func:`~detection.detectors.kernels.label_runs`) of the shrunk frame's
    pixels more than ``delta`` above the ceiling, closed vertically over
    ``closing_rows`` so thin dark stripes do not split a node."""
    _, labels, stats = label_runs(closed_mask(coarse.excess, delta, closing_rows))
    return labels, stats
