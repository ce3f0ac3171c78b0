"""The thesis's detector (chapter 6.3): grayscale → box blur → binarisation →
Circle Hough Transform (OpenCV ``HOUGH_GRADIENT``, the two-stage 21HT) → boxes.

The thesis does not print its parameters; these are the values that gave this
very pipeline its best F1 on our ``thesis`` tuning frames (a grid over threshold,
blur size, accumulator threshold and centre distance on seeds 11–13, 180 frames),
so the reference is measured at its strongest. The bench renders other seeds.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from detection.detectors.base import Detection, LazyGray, default_radius_range, make_detection, to_gray


@dataclass
class CHTDetector:
    """Box blur, fixed binarisation threshold, ``cv2.HoughCircles``."""

    name: str = "cht"
    blur_ksize: int = 3
    threshold: int = 60
    dp: float = 1.0
    canny_high: float = 100.0  # param1: binary edges are 0→255, so anything below 255 works
    accumulator: float = 12.0  # param2: votes a centre needs
    min_dist_rel: float = 2.0  # minimum centre distance, relative to the smallest radius

    def detect(self, image: np.ndarray | LazyGray) -> list[Detection]:
        gray = to_gray(image)
        h, w = gray.shape
        blurred = cv2.blur(gray, (self.blur_ksize, self.blur_ksize))
        _, binary = cv2.threshold(blurred, self.threshold, 255, cv2.THRESH_BINARY)
        rmin, rmax = default_radius_range(w, h)
        circles = cv2.HoughCircles(
            binary,
            cv2.HOUGH_GRADIENT,
            dp=self.dp,
            minDist=max(4.0, self.min_dist_rel * 2 * rmin),
            param1=self.canny_high,
            param2=self.accumulator,
            minRadius=int(rmin),
            maxRadius=int(rmax),
        )
        found: list[Detection] = []
        if circles is None:
            return found
        # OpenCV returns circles by decreasing accumulator votes; the rank is the score.
        n = circles.shape[1]
        for i, (cx, cy, r) in enumerate(np.asarray(circles[0], dtype=float)):
            det = make_detection(cx, cy, r, 1.0 - i / max(n, 1), w, h, method="cht")
            if det is not None:
                found.append(det)
        return found
