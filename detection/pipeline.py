"""One frame through the whole pipeline: detect → fingerprint → identify → localise.

:func:`process_frame` is what the ``detect`` command, a Celery task and the API
call; :meth:`FrameResult.to_dict` is the JSON contract of ``manage.py detect``.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass

import numpy as np

from detection import fingerprint, localise_kernels
from detection.camera import Camera
from detection.detectors import Detector, detect_along, get_detector, kernels
from detection.detectors.base import Detection, LazyGray
from detection.detectors.kernels import kth_smallest_u8
from detection.fingerprint import read_node
from detection.identify import Tolerance, identify
from detection.lights import NodeLight
from detection.localise import PoseEstimate, localise

_DETECTORS: dict[str, Detector] = {}


@dataclass
class FrameResult:
    """Everything the pipeline found in one frame."""

    width: int
    height: int
    elapsed_ms: float
    detections: list[Detection]
    pose: PoseEstimate | None
    detector: str

    def to_dict(self, image: str | None = None) -> dict:
        """The ``detect --json`` object of this frame."""
        return {
            "image": image,
            "width": self.width,
            "height": self.height,
            "elapsed_ms": round(self.elapsed_ms, 3),
            "detections": [d.to_dict() for d in self.detections],
            "pose": self.pose.to_dict() if self.pose else None,
        }


def detector_named(name: str | None) -> Detector:
    """A shared instance of a registered detector (detectors keep no state per frame)."""
    key = name or ""
    if key not in _DETECTORS:
        _DETECTORS[key] = get_detector(name)
    return _DETECTORS[key]


@functools.cache
def warm_up_kernels() -> None:
    """Compile (or load from numba's on-disk cache) the detector's, the stripe
    reading's and the localisation's kernels once per process, so a frame's ``elapsed_ms`` never counts it
    (:func:`process_frame` calls it before it starts the clock)."""
    kernels.warm_up()
    fingerprint.warm_up()
    localise_kernels.warm_up()


def process_frame(
    image: np.ndarray,
    camera: Camera | None = None,
    nodes: list[NodeLight] | None = None,
    detector: str | Detector | None = None,
    tolerance: Tolerance | None = None,
) -> FrameResult:
    """Run the pipeline on a decoded frame (BGR, BGRA or gray).

    Without a row time there are no fingerprints, without nodes no identities,
    and without a camera geometry (focal length, height) and nodes no pose.
    """
    det = detector_named(detector) if detector is None or isinstance(detector, str) else detector
    warm_up_kernels()  # once per process: compiling or loading the kernels is no frame's time
    start = time.perf_counter()
    # Detectors and the fingerprints read gray levels where they need them only.
    gray = LazyGray(image)
    h, w = gray.shape
    detections = detect_along(det, gray, camera.readout_axis if camera is not None else "y")
    cam = camera.resolved(w, h) if camera is not None else None
    if cam is not None and cam.row_time_us and detections:
        step = max(8, int(math.sqrt(h * w / 40_000)))  # some 40 000 samples at most
        sample = gray.sparse(step)
        background = float(kth_smallest_u8(sample, sample.size // 2))
        for d in detections:
            reading = read_node(gray, d, cam, background)
            d.fingerprint = reading.fingerprint
            d.fingerprint_reason = reading.reason
            if reading.duty_range is not None:
                d.extra["duty_range"] = reading.duty_range
    pose = None
    if nodes:
        identify(detections, nodes, tolerance, cam)
        if cam is not None and cam.can_localise:
            pose = localise(detections, nodes, cam)
    elapsed = (time.perf_counter() - start) * 1000.0
    return FrameResult(w, h, elapsed, detections, pose, det.name)
