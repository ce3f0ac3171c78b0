"""Light waveforms integrated over a rolling shutter's exposure window.

Row ``r`` of a frame starting at ``t0`` integrates the light from
``t0 + r·row_time`` to ``t0 + r·row_time + exposure``; what a row sees is the mean of
the waveform over that window. Both waveforms have closed-form integrals, so a
row costs O(1) whatever the exposure.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Waveform:
    """A light's intensity over time, 0–1 relative to fully on.

    ``pwm``: on for the first ``duty`` of each period. ``sin``: ``offset + amplitude·sin``
    (a node's sine has offset 0.5 and amplitude 0.5·depth; a mains-powered fixture
    has offset near 1 and a small 100 Hz ripple). ``const``: always ``offset``.
    """

    kind: str  # "pwm" | "sin" | "const"
    frequency_hz: float = 0.0
    duty: float = 0.5
    offset: float = 1.0
    amplitude: float = 0.0
    phase: float = 0.0  # in cycles, 0–1

    @property
    def peak(self) -> float:
        """The brightest instantaneous level, used to scale exposure."""
        if self.kind == "pwm":
            return 1.0
        return self.offset + abs(self.amplitude)


def _pwm_cumulative(x: np.ndarray, duty: float) -> np.ndarray:
    """∫₀ˣ pwm(ξ) dξ with x in cycles."""
    whole = np.floor(x)
    return whole * duty + np.minimum(x - whole, duty)


def row_means(wave: Waveform, rows: np.ndarray, t0_s: float, row_time_us: float, exposure_us: float) -> np.ndarray:
    """Mean of ``wave`` over each row's exposure window (one value a row)."""
    rows = np.asarray(rows, dtype=np.float64)
    start = t0_s + rows * row_time_us * 1e-6
    if wave.kind == "const" or wave.frequency_hz <= 0:
        return np.full(rows.shape, wave.offset, dtype=np.float64)
    f = wave.frequency_hz
    x0 = f * start + wave.phase
    span = f * exposure_us * 1e-6  # window length in cycles
    x1 = x0 + span
    if wave.kind == "pwm":
        return (_pwm_cumulative(x1, wave.duty) - _pwm_cumulative(x0, wave.duty)) / span
    if wave.kind == "sin":
        integral = wave.offset * span + wave.amplitude * (np.cos(2 * np.pi * x0) - np.cos(2 * np.pi * x1)) / (2 * np.pi)
        return integral / span
    raise ValueError(f"unknown waveform kind {wave.kind!r}")


def stripe_period_rows(frequency_hz: float, row_time_us: float) -> float:
    """docs/camera-model.md: a node blinking at F Hz paints stripes every 1e6 / (F · row_time_us) rows."""
    return 1e6 / (frequency_hz * row_time_us)
