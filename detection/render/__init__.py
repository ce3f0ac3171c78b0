"""Synthetic rolling-shutter frames of a VLP ceiling, with ground truth.

:mod:`.physics` integrates waveforms over a row's exposure, :mod:`.frame` renders
one frame, :mod:`.presets` draws scenes (``thesis``, ``hard``, ``phone``) and :mod:`.dataset`
writes and reads datasets.
"""

from detection.render.dataset import load_dataset, write_dataset
from detection.render.presets import PRESETS

__all__ = ["PRESETS", "load_dataset", "write_dataset"]
