"""Detector registry: a name → a factory of objects with ``detect(image) -> list[Detection]``
(``image`` a decoded frame or a :class:`~detection.detectors.base.LazyGray` of one).

``blob`` (the default) is ours; ``cht`` is the thesis's pipeline, kept as the
reference to measure against.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np

from detection.detectors.base import Detection, LazyGray
from detection.detectors.blob import BlobDetector
from detection.detectors.cht import CHTDetector

DEFAULT_DETECTOR = "blob"


class Detector(Protocol):
    name: str

    def detect(self, image: np.ndarray | LazyGray) -> list[Detection]: ...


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

__all__ = ["DEFAULT_DETECTOR", "Detection", "Detector", "available", "get_detector", "register"]
