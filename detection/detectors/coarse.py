"""The blob detector's one pass over the whole frame, at reduced resolution.

Everything here touches every pixel, so it runs on a shrunk copy of the frame and
in OpenCV (the noise estimate's histogram is one compiled pass,
:func:`~detection.detectors.kernels.neighbour_difference_median`): halving with
``INTER_AREA`` (a plain 2×2 mean, OpenCV's fast path;
a direct shrink by 4 or more costs several times as much), block statistics by
further halving, then threshold, vertical closing and labelling. What it returns
(the labelled regions standing out of the ceiling) is all the detector reads at
full resolution, and only inside those regions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from detection.detectors.base import LazyGray
from detection.detectors.kernels import neighbour_difference_median

BACKGROUND_BLOCK_PX = 32  # frame pixels per cell of the ceiling map


@dataclass
class CoarseMap:
    """The shrunk frame, its ceiling level and the regions standing out of it."""

    scale: int  # frame pixels per pixel of the shrunk frame (which may average fewer)
    excess: np.ndarray  # the shrunk frame's level above the ceiling (uint8, saturating at 0)
    noise: float  # pixel noise of the full-resolution frame, DN
    ceiling: np.ndarray  # ceiling level under every pixel of the shrunk frame (uint8)
    background: float  # mean ceiling level
    peak: float  # highest level above the ceiling, DN

    def ceiling_at(self, x: float, y: float) -> float:
        """The ceiling level at a frame position."""
        h, w = self.ceiling.shape
        return float(self.ceiling[min(h - 1, max(0, int(y / self.scale))), min(w - 1, max(0, int(x / self.scale)))])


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
    """``image`` shrunk ``2**times``-fold by repeated 2×2 means."""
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


def ceiling_map(small: np.ndarray, block: int) -> tuple[np.ndarray, float]:
    """The ceiling's level under every pixel of ``small`` (uint8) and its mean: block
    means (``block`` rounded to a power of two), the darkest of each 3×3 blocks (so a
    node lifting its block does not lift the map), spread back over the blocks."""
    h, w = small.shape
    times = max(0, min(round(math.log2(max(1, block))), int(math.log2(max(1, min(h, w))))))
    size = 1 << times
    hb, wb = max(1, h // size), max(1, w // size)
    blocks = halve(small[: hb * size, : wb * size], times)
    blocks = cv2.erode(blocks, np.ones((3, 3), np.uint8), borderType=cv2.BORDER_REPLICATE)
    # Nearest is enough: the map only offsets a threshold that has a wide margin.
    return cv2.resize(blocks, (w, h), interpolation=cv2.INTER_NEAREST), float(blocks.mean())


def coarse_map(gray: LazyGray) -> CoarseMap:
    """Shrink the frame and measure its noise, ceiling and brightest excess."""
    h, w = gray.shape
    scale = candidate_scale(w, h)
    source, step = gray.sampled()
    if step > scale:
        source, step = gray[:, :], 1  # a small colour frame, read whole
    small = halve(source, int(math.log2(scale // step)))
    # A mean of k×k pixels has 1/k of their noise.
    noise = pixel_noise(small) * scale / step
    ceiling, background = ceiling_map(small, max(2, BACKGROUND_BLOCK_PX // scale))
    excess = cv2.subtract(small, ceiling)
    return CoarseMap(scale, excess, noise, ceiling, background, float(excess.max()))


def regions_above(coarse: CoarseMap, delta: float, closing_rows: int) -> tuple[np.ndarray, np.ndarray]:
    """Labels and stats (``cv2.connectedComponentsWithStats``) of the shrunk frame's
    pixels more than ``delta`` above the ceiling, closed vertically over
    ``closing_rows`` so thin dark stripes do not split a node."""
    _, mask = cv2.threshold(coarse.excess, delta, 1, cv2.THRESH_BINARY)
    mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, np.ones((closing_rows, 1), np.uint8))
    _, labels, stats, _ = cv2.connectedComponentsWithStatsWithAlgorithm(mask, 8, cv2.CV_32S, cv2.CCL_BBDT)
    return labels, stats
