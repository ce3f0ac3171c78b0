"""Read a node's fingerprint from the rolling-shutter stripes across its disk.

Rows are exposed one after another, so a light blinking at ``F`` Hz paints
horizontal stripes with a period of ``1e6 / (F · row_time_us)`` rows (DESIGN.md).
For one detected node we average the central part of each row into a *row
profile*, then:

- **period**: the peak of a harmonic-weighted periodogram (fundamental plus half
  the second and a third of the third harmonic, which keeps a pulse train's
  strong harmonics from being taken for its frequency) of the profile less a
  quadratic baseline (the diffuser's fall-off), refined by a least-squares fit
  of three harmonics over that baseline; frequency = 1e6 / (period · row_time_us).
  When half the frequency explains the profile clearly better, the reading was a
  second harmonic of a period too long for the node (``too_few_periods``);
- **duty cycle**: the share of rows above the middle of the profile's range,
  counted over whole periods. Exact for an exposure-blurred PWM while the node is
  not saturated; saturation clips the top and biases it upwards by at most the
  exposure over the period;
- **modulation**: a sine is symmetric (half its period above its middle), so a
  bright fraction far from one half is a PWM; near one half, a PWM profile sits at
  its two levels while a sine spends a third of its time between them; once the
  exposure is near or past a pulse's on (or off) time, or the top is clipped,
  the duty is only bounded (``StripeReading.duty_range``, which identification uses);
- **confidence**, and ``None`` with a reason instead of a guess when the frame
  cannot show enough: fewer than ``MIN_PERIODS`` periods across the node
  (``too_few_periods``), stripes washed out by a long exposure or saturation
  (``washed_out``), or no periodic pattern at all (``not_periodic``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from detection.camera import Camera
from detection.detectors.base import Detection
from detection.lights import Fingerprint

MIN_PERIODS = 2.0
MIN_DEPTH = 0.12
MIN_R2 = 0.65
MIN_ROWS = 8
PWM_SQUARENESS = 0.72
SUBHARMONIC_GAIN = 0.08
SATURATED_DN = 235.0  # a profile topping out here was clipped (a tinted white clips below 255 in gray)


@dataclass(frozen=True)
class StripeReading:
    """What the profile showed, known or not; ``fingerprint`` is None when unknown."""

    fingerprint: Fingerprint | None
    reason: str | None
    periods: float = 0.0
    depth: float = 0.0
    r2: float = 0.0
    # The duties the profile is consistent with: an exposure longer than a PWM's
    # on (or off) time shows every pulse (or dip) one exposure wide, whatever the duty.
    duty_range: tuple[float, float] | None = None


def row_profile(gray: np.ndarray, cx: float, cy: float, radius: float, width_share: float = 0.6) -> np.ndarray:
    """Mean of the central ``width_share`` of each chord of the circle, for the rows inside it."""
    h, w = gray.shape
    r0 = max(0, int(math.ceil(cy - 0.92 * radius)))
    r1 = min(h, int(math.floor(cy + 0.92 * radius)) + 1)
    if r1 - r0 < 1:
        return np.empty(0)
    rows = np.arange(r0, r1)
    half = width_share * np.sqrt(np.maximum(radius * radius - (rows - cy) ** 2, 0.0))
    left = np.minimum(np.maximum(np.floor(cx - half), 0), w).astype(np.intp)
    right = np.minimum(np.maximum(np.ceil(cx + half) + 1, 0), w).astype(np.intp)
    ok = right - left >= 2
    if not ok.all():
        if not ok.any():
            return np.empty(0)
        rows, left, right = rows[ok], left[ok], right[ok]
    # Row sums from an integral image of the node's own columns only (OpenCV, exact
    # in integers); row i's sum over [l, r) is ii[i+1, r] - ii[i+1, l] - ii[i, r] + ii[i, l].
    c0 = int(left.min())
    ii = cv2.integral(gray[r0:r1, c0 : int(right.max())])
    i, lc, rc = rows - r0, left - c0, right - c0
    sums = ii[i + 1, rc] - ii[i + 1, lc] - ii[i, rc] + ii[i, lc]
    return sums / (right - left)


def _spectrum(y: np.ndarray, oversample: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """Power on a frequency grid ``oversample`` times finer than 1/len (zero-padded FFT)."""
    n = y.size
    size = 1 << int(math.ceil(math.log2(oversample * n)))
    power = np.abs(np.fft.rfft(y, size)) ** 2 / n
    return np.arange(power.size) / size, power


def read_stripes(
    gray: np.ndarray, det: Detection, camera: Camera | None, background: float | None = None
) -> StripeReading:
    """The fingerprint of one detected node, or the reason it cannot be read."""
    if camera is None or not camera.row_time_us:
        return StripeReading(None, "no_row_time")
    prof = row_profile(gray, det.cx, det.cy, det.radius)
    n = prof.size
    if n < MIN_ROWS:
        return StripeReading(None, "too_few_periods")
    bg = float(np.median(gray[::8, ::8])) if background is None else background
    srt = np.sort(prof)
    lo, hi = float(srt[int(0.05 * (n - 1))]), float(srt[int(round(0.95 * (n - 1)))])
    depth = float((hi - lo) / max(hi + lo - 2 * bg, 1e-6))
    # Washed out first: a flat profile has no period worth counting (or searching for).
    if depth < MIN_DEPTH or hi - lo < 6.0:
        return StripeReading(None, "washed_out", 0.0, depth)
    # Remove level, slope and curvature (a halo gradient, the diffuser's fall-off
    # towards the rim) before the search.
    y = prof - _baseline(n) @ (_baseline(n).T @ prof)
    freqs, power = _spectrum(y)
    (usable,) = ((freqs >= 1.0 / n) & (freqs <= 0.45)).nonzero()
    if usable.size < 3:
        return StripeReading(None, "too_few_periods")
    # Harmonic sum on the FFT grid: bin k gets + 1/2 of bin 2k and + 1/3 of bin 3k.
    harmonic = power[usable].copy()
    for k, weight in ((2, 0.5), (3, 1.0 / 3.0)):
        idx = k * usable
        ok = idx < power.size
        harmonic[ok] += weight * power[idx[ok]]
    i = int(usable[int(harmonic.argmax())])
    f = float(freqs[i])
    if 0 < i < power.size - 1:
        a, b, c = power[i - 1], power[i], power[i + 1]
        denom = a - 2 * b + c
        if denom < 0:
            f += min(1.0, max(-1.0, float(0.5 * (a - c) / denom))) * float(freqs[1])
    if f * n < 0.8 * MIN_PERIODS:
        return StripeReading(None, "too_few_periods", f * n, depth)
    f, explained, explained_at_half = _refine(y, f)
    periods = f * n
    total = float(np.dot(y, y))  # y has no mean left
    r2 = float(explained / total) if total > 0 else 0.0
    if periods < MIN_PERIODS:
        return StripeReading(None, "too_few_periods", periods, depth, r2)
    if r2 < MIN_R2:
        return StripeReading(None, "not_periodic", periods, depth, r2)
    # A pulse train seen over too few periods can pass its second harmonic off as
    # its frequency: when half the frequency explains the profile clearly better,
    # the true period is too long for this node.
    if periods < 2 * MIN_PERIODS + 2 and explained_at_half / total > r2 + SUBHARMONIC_GAIN:
        return StripeReading(None, "too_few_periods", 0.5 * periods, depth, r2)
    period_rows = 1.0 / f
    whole = int(math.floor(periods)) * period_rows
    span = prof[: max(2, int(round(whole)))]
    mid = 0.5 * (lo + hi)
    duty = float((span > mid).mean())
    z = (prof - lo) / max(hi - lo, 1e-6)
    squareness = float(((z < 0.2) | (z > 0.8)).mean())
    # A sine is symmetric: half its period above its middle. A PWM far from 50 % duty
    # cannot pass for one however blurred; near 50 % only its flat tops tell.
    modulation = "pwm" if abs(duty - 0.5) > 0.12 or squareness >= PWM_SQUARENESS else "sin"
    duty_range = None
    if modulation == "sin":
        duty = 0.5
    elif camera.exposure_us:
        e = float(camera.exposure_us) / (period_rows * float(camera.row_time_us))
        duty_range = _duty_range(duty, e, saturated=hi >= SATURATED_DN)
        duty = _unblur_duty(duty, e, lo, hi, bg)
    frequency = 1e6 / (period_rows * float(camera.row_time_us))
    confidence = min(1.0, periods / (2 * MIN_PERIODS)) * min(1.0, depth / (3 * MIN_DEPTH)) * min(1.0, (r2 - 0.3) / 0.5)
    fp = Fingerprint(modulation, frequency, duty, round(float(max(0.0, confidence)), 3))
    return StripeReading(fp, None, periods, depth, r2, duty_range)


def _duty_range(measured: float, e: float, slack: float = 0.12, saturated: bool = False) -> tuple[float, float] | None:
    """The duties a measured bright fraction allows once the exposure (``e`` periods)
    is near or past the pulse's on or off time, or None when it pins the duty down.

    A pulse shorter than the exposure reads ``e`` wide whatever its width; so does a
    dip: only an upper (or lower) bound is left. A saturated profile's clipped top
    widens every pulse by up to ``e``, so its duty may be that much below the reading.
    """
    if not 0.0 < e < 1.0:
        return None
    ranges = []
    if measured <= 0.5 + slack and measured < e + slack:
        ranges.append((0.0, min(1.0, max(measured, e) + slack)))
    if measured >= 0.5 - slack and measured > 1.0 - e - slack:
        ranges.append((max(0.0, min(measured, 1.0 - e) - slack), 1.0))
    if saturated and e > 0.5 * slack:
        ranges.append((max(0.0, measured - e - slack), min(1.0, measured + slack)))
    if not ranges:
        return None
    return (min(r[0] for r in ranges), max(r[1] for r in ranges))


def _unblur_duty(measured: float, e: float, lo: float, hi: float, background: float) -> float:
    """Undo the exposure's blur on a PWM's bright fraction, where the profile allows.

    A row averages the light over an exposure of ``e`` periods. While ``e`` is below
    both the on and the off time the profile still reaches both levels and the
    middle crossing gives the duty exactly. Past the off time the dark dips no
    longer reach the floor and every dip reads ``e`` wide (bright fraction 1 − e),
    but the depth of the dip tells: ``lo = on − (1 − D)/e · (on − off)``, the off
    level being the unlit ceiling. (Past the on time, by symmetry, the pulses never
    reach the on level, which is unknown: that case is left as measured.)
    """
    if not 0.0 < e < 1.0 or hi - background <= 0:
        return measured
    if abs(measured - (1.0 - e)) < 0.08 and measured > 0.5:
        dip = (hi - lo) / (hi - background)  # how far the dip falls towards the floor
        return float(np.clip(1.0 - e * dip, 0.0, 1.0))
    return measured


_BASELINES: dict[int, np.ndarray] = {}


def _baseline(n: int) -> np.ndarray:
    """An orthonormal basis (n × 3) of a quadratic over ``n`` rows, cached by length."""
    q = _BASELINES.get(n)
    if q is None:
        t = np.linspace(-1.0, 1.0, n)
        q, _ = np.linalg.qr(np.column_stack([np.ones(n), t, t * t]))
        if len(_BASELINES) < 4096:
            _BASELINES[n] = q
    return q


def _explained(y: np.ndarray, freqs: np.ndarray) -> np.ndarray:
    """Variance of ``y`` that a quadratic baseline plus a 3-harmonic series explains,
    for each frequency of ``freqs`` (cycles per row): batched normal equations, one
    solve for all (harmonics at or above the Nyquist limit are left out)."""
    n = y.size
    # Design matrices as rows (freqs × 9 × n): baseline, then cos and sin of the
    # three harmonics, the upper two by the angle-sum identities (cheaper than trig).
    a = np.empty((freqs.size, 9, n))
    a[:, :3] = _baseline(n).T
    phase = (2 * np.pi) * freqs[:, None] * np.arange(n, dtype=np.float64)
    c1, s1 = np.cos(phase), np.sin(phase)
    a[:, 3], a[:, 6] = c1, s1
    a[:, 4], a[:, 7] = c1 * c1 - s1 * s1, 2.0 * c1 * s1
    a[:, 5], a[:, 8] = a[:, 4] * c1 - a[:, 7] * s1, a[:, 7] * c1 + a[:, 4] * s1
    for k, (cos_row, sin_row) in ((2, (4, 7)), (3, (5, 8))):
        aliased = k * freqs >= 0.5
        if aliased.any():
            a[aliased, cos_row] = a[aliased, sin_row] = 0.0
    aty = a @ y
    coef = np.linalg.solve(a @ a.transpose(0, 2, 1) + 1e-9 * np.eye(9), aty[:, :, None])[:, :, 0]
    return (coef * aty).sum(axis=1)


def _refine(y: np.ndarray, f: float, span: float = 0.04, steps: int = 5) -> tuple[float, float, float]:
    """The frequency near ``f`` whose 3-harmonic series explains most of ``y``, the
    variance it explains (over a quadratic baseline), and the most that half of it
    explains (searched the same way, for the subharmonic check).

    The periodogram peak is biased when only two or three periods are in view;
    a least-squares fit is not. Every frequency of both grids is fitted at once,
    and a parabola through the best of them and its neighbours places the maximum
    between grid points.
    """
    grid = f * (1.0 + np.linspace(-span, span, steps))
    explained = _explained(y, np.concatenate([grid, 0.5 * grid]))
    explained, half = explained[:steps], float(explained[steps:].max())
    best = int(explained.argmax())
    if 0 < best < steps - 1:
        lo, mid, hi = explained[best - 1 : best + 2]
        curve = lo - 2 * mid + hi
        if curve < 0:
            shift = 0.5 * (lo - hi) / curve
            return float(grid[best] + shift * (grid[1] - grid[0])), float(mid - 0.25 * (lo - hi) * shift), half
    return float(grid[best]), float(explained[best]), half
