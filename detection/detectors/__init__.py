"""Detector registry: a name → a factory of objects with ``detect(image) -> list[Detection]``
(``image`` a decoded frame or a :class:`~detection.detectors.base.LazyGray` of one).

``blob`` (the default) is ours (it hands photographs of 8 MP and more to
:class:`~detection.detectors.photo.PhotoDetector`, which is no choice of its own);
``cht`` is the thesis's pipeline, kept as the reference to measure against.
A detector whose class sets ``reads_readout_axis`` takes the camera's readout axis
(``detect(image, readout_axis)``); others are run on the transposed frame when the
sensor's rows are the image's columns (:func:`detect_along`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np

from detection.detectors.base import Detection, LazyGray, detect_across_columns
from detection.detectors.blob import BlobDetector
from detection.detectors.cht import CHTDetector

DEFAULT_DETECTOR = "blob"


class Detector(Protocol):
    name: str

    def detect(self, image: np.ndarray | LazyGray) -> list[Detection]: ...


def detect_along(detector: Detector, gray: LazyGray, readout_axis: str = "y") -> list[Detection]:
    """The detector's nodes of a frame whose sensor rows advance along ``readout_axis``."""
    if getattr(detector, "reads_readout_axis", False):
        return detector.detect(gray, readout_axis)
    if readout_axis == "x":
        return detect_across_columns(detector.detect, gray)
    return detector.detect(gray)


_REGISTRY: dict[str, Callable[[], Detector]] = {}


def register(name: str, factory: Callable[[], Detector]) -> None:
    """Make a detector available under ``name`` (replacing any before it)."""
    _REGISTRY[name] = factory


def available() -> list[str]:
    """Registered detector names, the default first."""
    return sorted(_REGISTRY, key=lambda n: (n != DEFAULT_DETECTOR, n))


def get_detector(name: str | None = None) -> Detector:
    """A fresh detector by name (the default when None); KeyError names the choices."""
    key = name or DEFAULT_DETECTOR
    try:
        return _REGISTRY[key]()
    except KeyError:
        raise KeyError(f"unknown detector {key!r}; choose one of {', '.join(available())}") from None


register("blob", BlobDetector)
register("cht", CHTDetector)

__all__ = ["DEFAULT_DETECTOR", "Detection", "Detector", "available", "detect_along", "get_detector", "register"]
