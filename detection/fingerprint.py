"""Read a node's fingerprint from the rolling-shutter stripes across its disk.

Rows are exposed one after another, so a light blinking at ``F`` Hz paints
horizontal stripes with a period of ``1e6 / (F · row_time_us)`` rows (docs/camera-model.md).
For one detected node we average the central part of each row into a *row
profile*, then:

- **period**: the peak of a harmonic-weighted periodogram (fundamental plus half
  the second and a third of the third harmonic, which keeps a pulse train's
  strong harmonics from being taken for its frequency) of the profile less a
  quadratic baseline (the diffuser's fall-off), refined by a least-squares fit
  of three harmonics over that baseline (on a long profile, harmonics past the
  Nyquist limit enter folded, as the rows sample them: a period of three rows
  needs them); frequency = 1e6 / (period · row_time_us).
  When half the frequency explains the profile clearly better, the reading was a
  second harmonic of a period too long for the node (``too_few_periods``); on a
  long profile, that octave, or twice the frequency where the rows fold it above
  the periodogram's range, is taken instead (``stripe_period``). A clipped train of
  dips a row wide, which the folded harmonics of a half or a third of its period
  explain as well, is refined at the dips' spacing (``_aliased_dip_train``).
  A clipped profile of few periods is then fitted with a model of the sensor
  (pulse train, exposure window, optics' blur, blooming along the column, clip)
  whose period replaces the harmonic one where it explains the profile clearly
  better (``_bloomed_period``; fitted to the rows out to PROFILE_REACH, a dip more
  at each end); a short profile below full scale, with a pulse train's
  exposure-window mean times a quadratic envelope (``_pulse_train_period``).
  A clipped node's halo beside the disk, lit while the same rows expose, shows its
  stripes below full scale: where the pulse train's model explains it, its period
  and the chord's are averaged (``_halo_period``);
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
  cannot show enough: fewer than ``MIN_PERIODS`` periods across the node, or
  fewer than ``MIN_CROSSINGS`` crossings of the profile's middle (two whole
  periods seen, not just fitted) (``too_few_periods``), stripes washed out by a long exposure or saturation
  (``washed_out``: but a clipped profile whose shallow dips form an even train is
  read by them), or no periodic pattern at all (``not_periodic``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from detection.camera import Camera
from detection.detectors.base import Detection, LazyGray
from detection.detectors.photo import line_profile
from detection.fingerprint_kernels import (
    WHOLE_SENSOR,
    colour_row_profile,
    duty_and_squareness,
    fit_bloomed,
    fit_pulse_train,
    gray_row_profile,
    halo_band_means,
    quadratic_basis,
    refine_frequency,
    rows_within,
    stripe_levels,
    stripe_period,
)
from detection.fingerprint_kernels import warm_up as warm_up_kernels
from detection.lights import Fingerprint

MIN_PERIODS = 2.0
# A node crossed by fewer than two whole periods fits a shorter period about as well
# as its own (such readings named the wrong node, 1.4–1.7 times too fast): the
# profile must also cross its middle on its own at least this many times.
MIN_CROSSINGS = 4
CROSSING_HYSTERESIS = 0.15
# A period of a few rows has its 2nd and 3rd harmonics past the Nyquist limit;
# their folded series is fitted too once the profile has rows enough for nine terms.
# 24 rows (15 left over the nine): a clipped node some 17 px in radius keeps about
# 27 rows of profile, and its 3.5-row period's sharp dips without their folded
# harmonics read as a pulse train of twice the period (the fit at half the frequency
# explained more), which named the wrong node.
ALIASED_HARMONICS_MIN_ROWS = 24
MIN_DEPTH = 0.12
MIN_R2 = 0.65
# A clipped profile's flat tops and sharp dips are further from three harmonics
# (far over full scale, one narrow dip a period: about half explained).
MIN_R2_CLIPPED = 0.5
# The profile's rows reach this share of the radius from the centre; on a clipped
# node, only the second share: an overexposed node's radius reads a little large,
# and its rows near the rim mix in the dark beyond it, which pulls the period off.
PROFILE_REACH = 0.92
CLIPPED_PROFILE_REACH = 0.8
MIN_ROWS = 8
PWM_SQUARENESS = 0.72
SUBHARMONIC_GAIN = 0.08
# On a long profile, a harmonic the rows fold onto another's frequency can put the
# periodogram's peak an octave out: near a period of 5 rows the 2nd harmonic of twice
# the frequency folds onto the fundamental (a node of 4.96 rows read at twice its
# frequency), and a frequency above the peak search's 0.45 cycles a row is read at
# one whose 2nd harmonic the rows fold onto it (2.1 rows read as 4.2 or 3.8). The
# octave that leaves at most this share of the other's unexplained variance is taken:
# a sine fitted at half its frequency leaves about as much as at its own (its 2nd
# harmonic is the sine), so it stays.
OCTAVE_RESIDUAL_SHARE = 0.5
OCTAVE_MIN_PERIODS = 2 * MIN_PERIODS + 2  # shorter, half the frequency is too few periods (below)
PEAK_MAX_FREQUENCY = 0.45  # cycles a row: harmonic_peak's upper limit
SATURATED_DN = 235.0  # a profile topping out here was clipped (a tinted white clips below 255 in gray)
# Far over full scale, the optics' blur spreads each clipped stripe by a pixel or two
# either way: rows a pulse's duty may read too wide by on a saturated profile.
SATURATED_SPREAD_ROWS = 4.0
# Far over full scale, with few periods in view, three harmonics do not describe the
# profile (flat clipped tops, narrow dips that blooming fills from both sides and, at
# the disk's top and bottom edge, from one side only) and their period was off by
# 1-2 %; a model of the sensor (exposure-window mean of a pulse train, the optics'
# blur, the excess charge spread along the column, the clip) fitted by least squares
# reads it to a few tenths of a percent. Past BLOOM_FIT_MAX_PERIODS periods the
# harmonic period is already good (more periods average the dips' errors out).
BLOOM_FIT_MAX_PERIODS = 5.0
# The model is fitted to the rows to this share of the radius, not only to the
# clipped share the harmonics are: it draws the disk's edge itself, and the rows
# near the rim hold a dip more at each end, which three or four periods in view need
# (on ten hard sets, readings more than 1 % off went from 12 to 8 of 453 nodes).
BLOOM_FIT_REACH = PROFILE_REACH
# Its period is taken only when the model explains nearly all of the profile's
# variance (a fit stuck in a wrong basin explains 0.1-0.4 of it, a good one 0.97+:
# of two nodes far over full scale, with some 26 and 36 rows, whose fits explained
# 0.976, one read 0.2 % off, the other 0.6 %, against 2 % by the harmonics)
BLOOM_FIT_MIN_R2 = 0.97
# and stays within this share of the harmonic period (it may move 10 %: a node 10 px
# in radius, its harmonic period 5.2 % long, was fitted to 0.1 %),
BLOOM_FIT_MAX_SHIFT = 0.07
# and leaves at most this share of what the harmonic fit leaves unexplained: clearly
# better, not just as good (a profile only just over full scale, which three
# harmonics still describe, left 0.3-0.4 of it and the fit's period was off by 1 %).
BLOOM_FIT_MAX_RESIDUAL_SHARE = 0.25
# A pulse train of twice the period cannot draw a period's every dip: its best fit
# leaves 11 times the residual or more (on ten hard sets). When it leaves less, the
# profile does not tell the two apart, and the harmonic reading stands: a clipped
# node of 1.9 periods read at twice its frequency fitted both (3 times the residual),
# and the fit moved the wrong reading onto another node's frequency, which named it.
BLOOM_FIT_MIN_HALF_RESIDUAL = 6.0
# Its starts: phases (share of the period) × duties × on levels; each start gets a
# few steps and the best of them is iterated on (24 starts).
BLOOM_FIT_PHASES = np.arange(6) / 6.0
BLOOM_FIT_DUTIES = np.array([0.3, 0.7])
BLOOM_FIT_LEVELS = np.array([3.0, 8.0])  # times full scale: from 3 alone, a node 6.4 times over stuck in a wrong basin
BLOOM_FIT_FIRST_STEPS = 8
BLOOM_FIT_STEPS = 30
# Below full scale, with few periods in view, three harmonics do not draw a pulse
# train's corners either, and read its period up to 1 % off; the exposure-window mean
# of a pulse train times a quadratic envelope (the optics blur the disk, not the
# stripes) draws it (on 13 hard sets: of 158 resolvable such nodes 156 within 1 %
# by the harmonics, 158 with the model, of all 448 such nodes 410 and 418).
PULSE_FIT_MAX_PERIODS = 6.0
# Its period is taken when it leaves at most this share of the harmonic fit's
# residual (a sine's fit leaves tens of times it) and stays within this share of the
# harmonic period.
PULSE_FIT_MAX_RESIDUAL_SHARE = 0.8
PULSE_FIT_MAX_SHIFT = 0.05
# Its starts (as the bloom fit's): far fewer than the bloom fit needs. On those 448
# nodes 2 phases × 1 duty read as many within 1 % as 6 × 2 did, in 0.06 ms a node, not
# 0.34 (it runs on one hard frame in 12, so its cost moves the median frame's).
PULSE_FIT_PHASES = np.array([0.0, 0.5])
PULSE_FIT_DUTIES = np.array([0.5])
# Far over full scale, the chord's rows are clipped flat, and its period rests on the
# few rows that are not; its readings were 1-2.6 % off where its models fail. The
# lens's halo (veiling glare) beside the disk takes its light while the same rows
# expose, so it carries the same stripes below full scale (:func:`_halo_period`):
# rows HALO_REACH of the radius from the centre, each the mean of its pixels below
# SATURATED_DN that lie HALO_NEAR to HALO_FAR px beyond the circle's edge (past the
# optics' blur and the sideways bloom), fitted with the pulse train's model.
HALO_NEAR, HALO_FAR = 3.0, 12.0
HALO_REACH = 0.9
HALO_MAX_PERIODS = 10.0  # with more periods in view the chord's reading is good already
# Its rows must hold this many periods: over fewer, the pulse train's fit moves its
# period by several per cent and still explains the rows (a node of 2.2 periods
# there was read 8 % slow, its fit explaining 0.97 of them).
HALO_MIN_PERIODS = 3.0
# The halo's swing is a few DN, so its reading is noisier (a median error of 0.2 %,
# against 0.06 % by the chord) but it fails elsewhere: where its fit explains nearly
# all of a swing this large, the two readings are averaged. On 4 hard sets of 1 600
# frames, of 495 resolvable clipped nodes, 489 were then within 1 %, against 485; the
# halo's reading alone, 486.
HALO_MIN_R2 = 0.93
HALO_MIN_SWING = 4.0  # DN: the standard deviation of the halo's rows
HALO_MAX_SHIFT = 0.07  # of the chord's period
HALO_FIT_DUTIES = np.array([0.3, 0.5, 0.7])
# A clipped profile three harmonics do not explain may still be a train of narrow
# dips (:func:`_dip_period`): rows below the clip by this share of the range are a
# dip's (its centroid weighted by the depth), one of them below the range's middle;
DIP_MARGIN = 0.1
# three dips or more (two spacings), spaced within this share of their median,
DIP_MIN_COUNT = 3
DIP_SPACING_SPREAD = 0.1
# and at most this share of the rows in dips (the rest clipped: a train of dips).
DIP_MAX_SHARE = 0.3
# A clipped profile's harmonic period may be an alias of its dips' spacing
# (:func:`_aliased_dip_train`): the spacing is this many periods or more, within this
# share, and no dip lies further than this share of the spacing off the train.
ALIAS_MIN_FACTOR = 2
ALIAS_FACTOR_SPREAD = 0.1
ALIAS_OFF_TRAIN = 0.25
ALIAS_MAX_CROSSINGS = 1.5  # the search runs below this many middle crossings a period (2 read right)
# A clipped profile shallower than MIN_DEPTH is still read when its dips form such a
# train at least this deep: shallower, each dip is a row or so a few DN down, which
# places it only to the row (a 3000 Hz sine 14 times over full scale: 2 % off).
DIP_TRAIN_MIN_DEPTH = 0.5 * MIN_DEPTH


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


def row_profile(
    gray: np.ndarray | LazyGray, cx: float, cy: float, radius: float, width_share: float = 0.6
) -> tuple[np.ndarray, int]:
    """Mean of the central ``width_share`` of each chord of the circle, for its rows
    within ``PROFILE_REACH`` of the centre, and the first of those rows."""
    colour = gray.colour() if isinstance(gray, LazyGray) else None
    if colour is None:  # a gray frame, read in place
        frame = gray.full if isinstance(gray, LazyGray) else gray
        return gray_row_profile(frame, float(cx), float(cy), float(radius), width_share, PROFILE_REACH)
    return colour_row_profile(*colour, float(cx), float(cy), float(radius), width_share, PROFILE_REACH)


REFINE_OFFSETS = 1.0 + np.linspace(-0.04, 0.04, 5)  # the refinement's grid, relative to the peak


def read_stripes(
    gray: np.ndarray, det: Detection, camera: Camera | None, background: float | None = None
) -> StripeReading:
    """The fingerprint of one detected node, or the reason it cannot be read."""
    if camera is None or not camera.row_time_us:
        return StripeReading(None, "no_row_time")
    full, first = row_profile(gray, det.cx, det.cy, det.radius)
    # The rows read (fewer on a clipped node), the sensor model's rows, their levels at
    # 5 % and 95 %, the rows less level, slope and curvature (a halo gradient, the
    # diffuser's fall-off towards the rim) for the period search, and their crossings
    # of the middle: one call.
    n, model_start, model_end, model_first, start, lo, hi, y, crossings = stripe_levels(
        full, first, float(det.cy), float(det.radius), gray.shape[0],
        CLIPPED_PROFILE_REACH, BLOOM_FIT_REACH, SATURATED_DN, CROSSING_HYSTERESIS,
    )  # fmt: skip
    if n < MIN_ROWS:
        return StripeReading(None, "too_few_periods")
    prof, model_prof = full[start : start + n], full[model_start:model_end]
    bg = float(np.median(gray[::8, ::8])) if background is None else background
    depth = float((hi - lo) / max(hi + lo - 2 * bg, 1e-6))
    clipped = hi >= SATURATED_DN
    dip_period = None  # a clipped profile's dip spacing (_dip_period), once asked for
    # Washed out first: a flat profile has no period worth counting (or searching for);
    # but a clipped one whose shallow dips are a train (a sine far over full scale,
    # its troughs half filled by blooming) shows its stripes.
    if depth < MIN_DEPTH or hi - lo < 6.0:
        if clipped and depth >= DIP_TRAIN_MIN_DEPTH:
            dip_period = _dip_period(prof, lo, hi)
        if not dip_period:
            return StripeReading(None, "washed_out", 0.0, depth)
    # Two whole periods must be seen, not just fitted; checked before the period
    # search, which it spares most nodes too small for their stripes.
    if crossings < MIN_CROSSINGS:
        return StripeReading(None, "too_few_periods", 0.0, depth)
    # The periodogram on a grid 8 times finer than 1/n (zero-padded FFT), its
    # harmonic sum's peak (bin k gets + 1/2 of bin 2k and + 1/3 of bin 3k, folded
    # back past the Nyquist limit on a long profile), refined, its octave checked.
    f, explained, explained_at_half, total, refined = stripe_period(
        y, _aliased(n), REFINE_OFFSETS, 0.8 * MIN_PERIODS, OCTAVE_MIN_PERIODS, OCTAVE_RESIDUAL_SHARE, PEAK_MAX_FREQUENCY
    )
    if f < 0:
        return StripeReading(None, "too_few_periods")
    if not refined:  # the peak shows too few periods to fit
        return StripeReading(None, "too_few_periods", f * n, depth)
    periods = f * n
    r2 = float(explained / total) if total > 0 else 0.0  # y has no mean left
    if periods < MIN_PERIODS:
        return StripeReading(None, "too_few_periods", periods, depth, r2)
    if r2 < (MIN_R2_CLIPPED if clipped else MIN_R2):
        if dip_period is None:
            dip_period = _dip_period(prof, lo, hi) if clipped else 0.0
        if dip_period <= 0.0:
            return StripeReading(None, "not_periodic", periods, depth, r2)
        f = 1.0 / dip_period
        periods = f * n
    # A clipped train of narrow dips may have been read at a multiple of its frequency:
    # the fit is refined at the dips' spacing instead. Such a reading crosses the
    # middle at most once a period, not twice, which spares the search most nodes.
    if clipped and crossings < ALIAS_MAX_CROSSINGS * periods:
        spacing = _aliased_dip_train(prof, lo, hi, 1.0 / f)
        if spacing:
            basis = quadratic_basis(n)
            g, g_explained, g_half, _ = refine_frequency(y, basis, 1.0 / spacing, REFINE_OFFSETS, _aliased(n))
            if g_explained / total >= MIN_R2_CLIPPED:
                f, explained, explained_at_half = g, g_explained, g_half
                periods, r2 = f * n, float(explained / total)
    # A pulse train seen over too few periods can pass its second harmonic off as
    # its frequency: when half the frequency explains the profile clearly better,
    # the true period is too long for this node.
    if periods < 2 * MIN_PERIODS + 2 and explained_at_half / total > r2 + SUBHARMONIC_GAIN:
        return StripeReading(None, "too_few_periods", 0.5 * periods, depth, r2)
    period_rows = 1.0 / f
    # Few periods in view: a model of the profile reads the period where it explains
    # the profile better than the harmonics (whose fit left this a row; y has no mean).
    exposure_rows = float(camera.exposure_us or 0.0) / float(camera.row_time_us)
    harmonic_residual = (total - explained) / n
    if clipped and periods < BLOOM_FIT_MAX_PERIODS and exposure_rows:
        sensor = (-model_first, gray.shape[0] - model_first)  # the frame's rows, in the profile's
        period_rows = _bloomed_period(
            model_prof, period_rows, exposure_rows, lo, hi, det.cy - model_first, det.radius, harmonic_residual, sensor
        )
        periods = n / period_rows
    elif not clipped and periods < PULSE_FIT_MAX_PERIODS and exposure_rows:
        period_rows = _pulse_train_period(prof, period_rows, exposure_rows, harmonic_residual)
        periods = n / period_rows
    if clipped and exposure_rows and periods < HALO_MAX_PERIODS:
        halo = _halo_period(gray, det, period_rows, exposure_rows)
        if halo:
            period_rows = 0.5 * (period_rows + halo)
            periods = n / period_rows
    whole = int(math.floor(periods)) * period_rows
    duty, squareness = duty_and_squareness(prof, max(2, int(round(whole))), lo, hi)
    # A sine is symmetric: half its period above its middle. A PWM far from 50 % duty
    # cannot pass for one however blurred; near 50 % only its flat tops tell.
    modulation = "pwm" if abs(duty - 0.5) > 0.12 or squareness >= PWM_SQUARENESS else "sin"
    duty_range = None
    if modulation == "sin":
        duty = 0.5
    elif exposure_rows:
        e = exposure_rows / period_rows
        spread = SATURATED_SPREAD_ROWS / period_rows if clipped else 0.0
        duty_range = _duty_range(duty, e, saturated=clipped, spread=spread)
        if not clipped:  # a clipped top hides the on level the dip's depth is read against
            duty = _unblur_duty(duty, e, lo, hi, bg)
    frequency = 1e6 / (period_rows * float(camera.row_time_us))
    confidence = min(1.0, periods / (2 * MIN_PERIODS)) * min(1.0, depth / (3 * MIN_DEPTH)) * min(1.0, (r2 - 0.3) / 0.5)
    fp = Fingerprint(modulation, frequency, duty, round(float(max(0.0, confidence)), 3))
    return StripeReading(fp, None, periods, depth, r2, duty_range)


# --- along either axis, and photographs ---------------------------------------------

# A photograph's node (the ``photo`` detector's) is a soft glow whose stripes fade out
# well past its disk: its profile runs this many times the blob's half extent along
# the readout axis, and averages a band as wide across it.
PHOTO_PROFILE_REACH = 1.5
PHOTO_ENVELOPE_SHARE = 4  # the envelope is the profile smoothed over 1/this of its length
PHOTO_MIN_DEPTH = 0.12  # the swing over the envelope a readable profile shows (photo.MIN_STRIPE_DEPTH)
PHOTO_ZERO_PAD = 16  # the periodogram's grid is this many times finer than 1/n
CROP_PAD_PX = 16  # beyond the disk, a transposed crop keeps the halo the reading looks at
# The periodogram's peak over a few periods is a few per cent wide: the period is then
# the one whose fundamental and harmonics explain most of the swing, on this grid of
# relative offsets from the peak.
PHOTO_REFINE = 1.0 + np.linspace(-0.05, 0.05, 11)  # 1 % steps, then
PHOTO_REFINE_FINE = 1.0 + np.linspace(-0.01, 0.01, 9)  # 0.25 % steps round the best
PHOTO_HARMONICS = 3


def read_node(gray, det: Detection, camera: Camera | None, background: float | None = None) -> StripeReading:
    """The fingerprint of one detection, its stripes read along the camera's readout axis.

    A photograph's detection is read by :func:`read_photo_stripes`; any other along the
    rows by :func:`read_stripes` (on a transposed crop round it when the sensor's rows
    are the image's columns)."""
    if camera is None or not camera.row_time_us:
        return StripeReading(None, "no_row_time")
    if det.extra.get("method") == "photo":
        return read_photo_stripes(gray, det, camera)
    if camera.readout_axis == "y":
        return read_stripes(gray, det, camera, background)
    h, w = gray.shape
    pad = det.radius * 1.1 + CROP_PAD_PX
    x0, x1 = max(0, int(det.cx - pad)), min(w, int(math.ceil(det.cx + pad)))
    y0, y1 = max(0, int(det.cy - pad)), min(h, int(math.ceil(det.cy + pad)))
    crop = np.ascontiguousarray(gray[y0:y1, x0:x1].T)
    turned = Detection(det.cy - y0, det.cx - x0, det.radius, det.score, det.bbox)
    return read_stripes(crop, turned, camera, background)


def photo_profile(gray, det: Detection, axis: str) -> np.ndarray:
    """A photograph's node profile along the readout axis, as a swing over its smooth
    envelope (level / envelope − 1): the stripes multiply the glow's fall-off."""
    reach = PHOTO_PROFILE_REACH * float(det.extra.get("reach") or det.radius)
    prof = line_profile(gray, det.cx, det.cy, reach, axis)
    n = prof.size
    if n < MIN_ROWS:
        return np.empty(0)
    k = max(3, (n // PHOTO_ENVELOPE_SHARE) | 1)
    pad = np.pad(prof, k // 2, mode="reflect")
    envelope = np.convolve(pad, np.ones(k) / k, mode="valid")
    return prof / np.maximum(envelope, 1.0) - 1.0


def read_photo_stripes(gray, det: Detection, camera: Camera) -> StripeReading:
    """A photograph's node: the peak of the periodogram (windowed, zero-padded FFT) of
    its profile's swing, over periods from two rows to half the profile, refined by a
    parabola through the peak. The swing profile is kept on the detection
    (``extra["stripe_profile"]``) for identification by known lights
    (:func:`detection.identify.explained_by`). The duty cycle is not read (a glow's
    fall-off within a period biases it), so it is left unbounded."""
    y = photo_profile(gray, det, camera.readout_axis)
    n = y.size
    if n < MIN_ROWS:
        return StripeReading(None, "too_few_periods")
    det.extra["stripe_profile"] = y
    depth = float(math.sqrt(2.0) * y.std())
    if depth < PHOTO_MIN_DEPTH:
        return StripeReading(None, "washed_out", 0.0, depth)
    size = PHOTO_ZERO_PAD * n
    power = np.abs(np.fft.rfft((y - y.mean()) * np.hanning(n), size)) ** 2
    freqs = np.fft.rfftfreq(size)
    band = (freqs >= MIN_PERIODS / n) & (freqs <= PEAK_MAX_FREQUENCY)
    if not band.any():
        return StripeReading(None, "too_few_periods", 0.0, depth)
    i = int(np.argmax(np.where(band, power, 0.0)))
    shift = 0.0
    if 0 < i < power.size - 1:
        a, b, c = np.log(power[i - 1 : i + 2] + 1e-12)
        shift = 0.5 * (a - c) / (a - 2 * b + c) if a - 2 * b + c < 0 else 0.0
    f = (i + shift) / size  # cycles a row
    for grid in (PHOTO_REFINE, PHOTO_REFINE_FINE):
        f *= float(grid[int(np.argmax(harmonic_shares(y, f * grid, PHOTO_HARMONICS)))])
    periods = f * n
    total = float(power[1:].sum())
    r2 = float(power[max(0, i - PHOTO_ZERO_PAD) : i + PHOTO_ZERO_PAD + 1].sum() / total) if total > 0 else 0.0
    frequency = 1e6 * f / float(camera.row_time_us)
    confidence = min(1.0, periods / (2 * MIN_PERIODS)) * min(1.0, depth / (3 * PHOTO_MIN_DEPTH))
    fp = Fingerprint("pwm", frequency, 0.5, round(float(max(0.0, confidence)), 3))
    return StripeReading(fp, None, periods, depth, r2, (0.0, 1.0))


def harmonic_share(y: np.ndarray, f: float, harmonics: int = 1, skip: tuple[int, ...] = ()) -> float:
    """Share (0–1) of the variance of ``y`` (a value a row) that a linear trend plus
    sines at ``f`` cycles a row and its harmonics up to ``harmonics`` (those below
    the rows' Nyquist limit, and not in ``skip``) explain, by least squares."""
    return float(harmonic_shares(y, np.array([f]), harmonics, skip)[0])


def harmonic_shares(
    y: np.ndarray, fs: np.ndarray, harmonics: int = 1, skip: tuple[int, ...] = (), keep: np.ndarray | None = None
) -> np.ndarray:
    """:func:`harmonic_share` at each of the frequencies ``fs`` (cycles a row), in one
    batched solve of the normal equations. A frequency at or past the Nyquist limit
    explains nothing; a harmonic past it (for the batch's highest frequency) or in
    ``skip`` is left out of the whole batch, and ``keep`` (frequencies × harmonics,
    bool) leaves harmonics out of single fits."""
    y = np.asarray(y, dtype=float)
    fs = np.asarray(fs, dtype=float)
    n = y.size
    out = np.zeros(fs.size)
    ok = (fs > 0.0) & (fs < 0.5)
    if n < 4 or not ok.any():
        return out
    y = y - y.mean()
    total = float(y @ y)
    if total <= 0.0:
        return out
    f = fs[ok]
    rows = np.arange(n, dtype=float)
    ks = [k for k in range(1, harmonics + 1) if k not in skip and k * f.max() < 0.5]
    m = len(ks)
    # The basis laid out (frequencies, terms, rows), each term's rows contiguous.
    basis = np.empty((f.size, 2 + 2 * m, n))
    basis[:, 0] = 1.0
    basis[:, 1] = rows - rows.mean()
    # Harmonic k's cosine and sine from the fundamental's by the angle-addition rule
    # (one pair of transcendental calls, not one a harmonic).
    phase = (2.0 * np.pi * f)[:, None] * rows[None, :]
    c1, s1 = np.cos(phase), np.sin(phase)
    ck, sk = c1, s1
    for k in range(1, max(ks) + 1):
        if k > 1:
            ck, sk = ck * c1 - sk * s1, sk * c1 + ck * s1
        if k in ks:
            j = ks.index(k)
            basis[:, 2 + j], basis[:, 2 + m + j] = ck, sk
    if keep is not None:
        use = np.asarray(keep, bool)[ok][:, [k - 1 for k in ks]]
        basis[:, 2 : 2 + m] *= use[:, :, None]
        basis[:, 2 + m :] *= use[:, :, None]
    gram = basis @ basis.transpose(0, 2, 1)
    proj = basis @ y
    # A left-out harmonic's terms are zero: a whisker of ridge keeps the solve regular.
    gram += 1e-9 * n * np.eye(gram.shape[1])
    coef = np.linalg.solve(gram, proj[..., None])[..., 0]
    explained = (coef * proj).sum(axis=1)  # yᵀXβ: what the fit takes from yᵀy
    out[ok] = np.clip(explained / total, 0.0, 1.0)
    return out


def _dips(prof: np.ndarray, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A clipped profile's dips: the centroids (weighted by the depth below the clip)
    of its runs of rows DIP_MARGIN of the range or more below the clip that touch
    neither end, whether each reaches below the range's middle (deep), and which rows
    are below."""
    below = prof < hi - DIP_MARGIN * (hi - lo)
    middle = 0.5 * (lo + hi)
    n = prof.size
    centres, deep = [], []
    i = 0
    while i < n:
        if not below[i]:
            i += 1
            continue
        j = i
        while j < n and below[j]:
            j += 1
        if i > 0 and j < n:
            w = hi - prof[i:j]
            centres.append(float(np.dot(np.arange(i, j), w) / w.sum()))
            deep.append(bool((prof[i:j] < middle).any()))
        i = j
    return np.asarray(centres), np.asarray(deep, dtype=bool), below


def _even_deep_dips(prof: np.ndarray, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray, float, np.ndarray] | None:
    """A clipped profile's dips (:func:`_dips`: all centroids, then the deep ones),
    the deep ones' median spacing and the rows below, or None unless the deep dips
    are DIP_MIN_COUNT or more spaced within DIP_SPACING_SPREAD of that median."""
    centres, deep, below = _dips(prof, lo, hi)
    c = centres[deep]
    if c.size < DIP_MIN_COUNT:
        return None
    spacing = np.diff(c)
    mid = float(np.median(spacing))
    if mid <= 0 or np.abs(spacing / mid - 1.0).max() > DIP_SPACING_SPREAD:
        return None
    return centres, c, mid, below


def _dip_period(prof: np.ndarray, lo: float, hi: float) -> float:
    """The spacing of a clipped profile's dips (rows), or 0 when they are not a train.

    Far over full scale with a short off time, each period shows as a dip a row or
    two wide in a field clipped flat, which three harmonics do not describe (they
    explained 0.4-0.5 of such profiles); the dips' centroids (weighted by depth below
    the clip) are spaced a period apart. A dip touching the profile's ends is cut
    and left out; the dips must be DIP_MIN_COUNT or more, their spacings within
    DIP_SPACING_SPREAD of their median (none missing, none split), and the rows
    between them clipped."""
    train = _even_deep_dips(prof, lo, hi)
    if train is None:
        return 0.0
    _, c, mid, below = train
    # Nor may the profile run on further than a spacing past the first or last dip
    # (dips missed there: blooming filled them, and the train seen is not the node's).
    if max(c[0], prof.size - 1 - c[-1]) > (1.0 + DIP_SPACING_SPREAD) * mid:
        return 0.0
    if below.mean() > DIP_MAX_SHARE:
        return 0.0
    k = np.arange(c.size)
    return float(np.polyfit(k, c, 1)[0])


def _aliased_dip_train(prof: np.ndarray, lo: float, hi: float, period: float) -> float:
    """The spacing of a clipped profile's deep dips (rows) when ``period`` (the
    harmonic one) divides it ALIAS_MIN_FACTOR times or more, or 0.

    A train of dips a row wide, in a field clipped flat, holds its harmonics at
    nearly equal strength; sampled by the rows, those of a half or a third of its
    period fold onto its own, and the harmonic fit there explains the profile as
    well (on hard sets, such nodes of 5-10 rows a period were read at twice or three
    times their frequency). The rows still show the period: the dips are that far
    apart, and none lies between them (where blooming fills every other dip of a
    short period, the shallow ones lie half way)."""
    train = _even_deep_dips(prof, lo, hi)
    if train is None:
        return 0.0
    centres, c, mid, _ = train
    factor = round(mid / period)
    if factor < ALIAS_MIN_FACTOR or abs(mid / (factor * period) - 1.0) > ALIAS_FACTOR_SPREAD:
        return 0.0
    phase = (centres - c[0]) / mid  # every dip, the shallow ones too, on the train
    if np.abs(phase - np.rint(phase)).max() > ALIAS_OFF_TRAIN:
        return 0.0
    return mid


def _bloomed_period(
    prof: np.ndarray,
    period: float,
    exposure: float,
    lo: float,
    hi: float,
    centre: float,
    radius: float,
    harmonic_residual: float,
    sensor: tuple[int, int] = WHOLE_SENSOR,
) -> float:
    """The period of the bloom-aware model fitted to a clipped profile (``hi``: its
    clip level; ``centre``: the disk's centre and ``sensor`` the frame's first and
    end rows, in profile rows), or ``period`` (the harmonic one, whose fit left
    ``harmonic_residual``, its mean square a row) when the model does not explain
    the profile clearly better (``prof``: its rows to BLOOM_FIT_REACH)."""
    fitted, cost = _fit_bloomed(prof, exposure, hi, centre, radius, period, lo, sensor)
    if _explained_share(prof, cost) < BLOOM_FIT_MIN_R2 or abs(fitted[0] / period - 1.0) > BLOOM_FIT_MAX_SHIFT:
        return period
    if cost / prof.size > BLOOM_FIT_MAX_RESIDUAL_SHARE * harmonic_residual:
        return period
    _, half_cost = _fit_bloomed(prof, exposure, hi, centre, radius, 2.0 * period, lo, sensor)
    if half_cost < BLOOM_FIT_MIN_HALF_RESIDUAL * cost:
        return period
    return float(fitted[0])


def _pulse_train_period(prof: np.ndarray, period: float, exposure: float, harmonic_residual: float) -> float:
    """The period of the pulse-train model fitted to a profile below full scale, or
    ``period`` (the harmonic one, whose fit left ``harmonic_residual``, its mean
    square a row) when the model does not explain the profile better."""
    fitted, cost = fit_pulse_train(
        prof, exposure, period, PULSE_FIT_PHASES, PULSE_FIT_DUTIES, BLOOM_FIT_FIRST_STEPS, BLOOM_FIT_STEPS
    )
    too_much_left = cost / prof.size > PULSE_FIT_MAX_RESIDUAL_SHARE * harmonic_residual
    if too_much_left or abs(fitted[0] / period - 1.0) > PULSE_FIT_MAX_SHIFT:
        return period
    return float(fitted[0])


def halo_profile(gray: np.ndarray | LazyGray, cx: float, cy: float, radius: float) -> np.ndarray | None:
    """The halo's rows beside a circle (see HALO_NEAR): each row's mean of its pixels
    HALO_NEAR to HALO_FAR px beyond the edge, on either side, below SATURATED_DN; None
    when a row has no such pixel (the frame's edge, a clipped halo) or the rows are
    fewer than MIN_ROWS."""
    h, w = gray.shape[:2]
    r0, r1 = rows_within(cy, radius, HALO_REACH, h)
    c0 = max(0, int(math.floor(cx - radius - HALO_FAR)))
    c1 = min(w, int(math.ceil(cx + radius + HALO_FAR)) + 1)
    if r1 - r0 < MIN_ROWS or c1 <= c0:
        return None
    prof = halo_band_means(gray[r0:r1, c0:c1], r0, c0, cx, cy, radius, HALO_NEAR, HALO_FAR, SATURATED_DN)
    return None if np.isnan(prof).any() else prof


def _halo_period(gray: np.ndarray | LazyGray, det: Detection, period: float, exposure: float) -> float | None:
    """The period of the pulse-train model fitted to a clipped node's halo
    (:func:`halo_profile`) near ``period`` (the chord's), or None when the halo is too
    faint or the model does not explain it (a sine's halo, another light beside it)."""
    prof = halo_profile(gray, det.cx, det.cy, det.radius)
    if prof is None or prof.size < HALO_MIN_PERIODS * period or float(prof.std()) < HALO_MIN_SWING:
        return None
    fitted, cost = fit_pulse_train(
        prof, exposure, period, BLOOM_FIT_PHASES, HALO_FIT_DUTIES, BLOOM_FIT_FIRST_STEPS, BLOOM_FIT_STEPS
    )
    if _explained_share(prof, cost) < HALO_MIN_R2 or abs(fitted[0] / period - 1.0) > HALO_MAX_SHIFT:
        return None
    return float(fitted[0])


def _explained_share(prof: np.ndarray, cost: float) -> float:
    """The share of the profile's variance a model fit leaving ``cost`` (its sum of
    squares) explains; 0 for a flat profile."""
    total = float(np.sum((prof - prof.mean()) ** 2))
    return 1.0 - cost / total if total > 0 else 0.0


def _fit_bloomed(
    prof: np.ndarray,
    exposure: float,
    hi: float,
    centre: float,
    radius: float,
    period: float,
    lo: float,
    sensor: tuple[int, int],
) -> tuple[np.ndarray, float]:
    """The bloom-aware model fitted near ``period`` from the module's starts."""
    return fit_bloomed(
        prof,
        exposure,
        hi,
        centre,
        radius,
        period,
        lo,
        BLOOM_FIT_PHASES,
        BLOOM_FIT_DUTIES,
        BLOOM_FIT_LEVELS,
        BLOOM_FIT_FIRST_STEPS,
        BLOOM_FIT_STEPS,
        sensor[0],
        sensor[1],
    )


def warm_up() -> None:
    """Compile (or load from numba's cache) the reading's kernels, on tiny inputs."""
    warm_up_kernels()


def _duty_range(
    measured: float, e: float, slack: float = 0.12, saturated: bool = False, spread: float = 0.0
) -> tuple[float, float] | None:
    """The duties a measured bright fraction allows once the exposure (``e`` periods)
    is near or past the pulse's on or off time, or None when it pins the duty down.

    A pulse shorter than the exposure reads ``e`` wide whatever its width; so does a
    dip: only an upper (or lower) bound is left. A saturated profile's clipped top
    widens every pulse by up to ``e``, and by the optics' blur of a light far over
    full scale (``spread`` periods), so its duty may be that much below the reading.
    """
    if not 0.0 < e < 1.0:
        return None
    ranges = []
    if measured <= 0.5 + slack and measured < e + slack:
        ranges.append((0.0, min(1.0, max(measured, e) + slack)))
    if measured >= 0.5 - slack and measured > 1.0 - e - slack:
        ranges.append((max(0.0, min(measured, 1.0 - e) - slack), 1.0))
    if saturated and e + spread > 0.5 * slack:
        ranges.append((max(0.0, measured - e - spread - slack), min(1.0, measured + slack)))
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


def _aliased(n: int) -> bool:
    """Whether a profile of ``n`` rows is long enough to fit folded harmonics too."""
    return n >= ALIASED_HARMONICS_MIN_ROWS
