"""Compiled (numba, nopython) kernels of the stripe reading (:mod:`detection.fingerprint`).

Why compiled: a node's row profile is a few dozen to a few hundred values, and on
the target machines each NumPy call costs one to a few microseconds whatever its
size, so reading a fingerprint was dozens of calls' overhead, not arithmetic.
Each kernel here is one stage of the reading as one call: the row profile, its
levels and quadratic detrend, the harmonic-weighted periodogram peak (NumPy's
FFT, which rocket-fft compiles in), the least-squares 3-harmonic refinement (every grid
frequency's 9×9 normal equations solved in place), the duty / squareness
counts, the halo's rows beside a clipped node, and the model fits of a short
profile (a clipped one's sensor model, an unclipped one's pulse train, a halo's
pulse train) by Levenberg-Marquardt least squares. The maths and
thresholds are those of the NumPy code they replace (kept as references in
``detection/tests/numpy_reference.py`` and compared in
``detection/tests/test_kernels.py``). ``cache=True`` keeps the compiled code on
disk, so only the first run compiles.
"""

from __future__ import annotations

import math

import numpy as np
import rocket_fft  # noqa: F401 (registers np.fft for numba: pocketfft, as NumPy's own FFT)
from numba import njit


@njit(cache=True)
def _chord(y, w, cx, cy, radius, width_share):
    """The columns [left, right) of the central ``width_share`` of row ``y``'s chord
    of the circle: floor(cx − half) to ceil(cx + half), both included, clipped to [0, w)."""
    half = width_share * math.sqrt(max(radius * radius - (y - cy) ** 2, 0.0))
    return int(min(max(math.floor(cx - half), 0.0), w)), int(min(max(math.ceil(cx + half) + 1.0, 0.0), w))


@njit("float64[:](uint8[:, :], int64, int64, int64, float64, float64, float64, float64)", cache=True)
def chord_means(region, r0, c0, w, cx, cy, radius, width_share):
    """Mean of the central ``width_share`` of each chord of the circle over the rows
    of ``region`` (the frame's rows from ``r0``, columns from ``c0``; wide enough for
    every chord), skipping rows whose clipped chord is under 2 px."""
    rows = region.shape[0]
    out = np.empty(rows)
    n = 0
    for i in range(rows):
        y = r0 + i
        left, right = _chord(y, w, cx, cy, radius, width_share)
        if right - left < 2:
            continue
        total = 0
        for x in range(left - c0, right - c0):
            total += region[i, x]
        out[n] = total / (right - left)
        n += 1
    return out[:n]


@njit(cache=True)
def chord_means_colour(image, green, r0, r1, cx, cy, radius, width_share):
    """:func:`chord_means` over the rows ``r0`` … ``r1 - 1`` of a colour frame (8-bit,
    C-contiguous BGR or BGRA), converting only the pixels it averages: to OpenCV's
    ``COLOR_BGR2GRAY`` to the bit (its 15-bit fixed-point weights and rounding), or,
    with ``green``, taking the green channel (as :class:`~detection.detectors.base.LazyGray`
    reads a very large frame). Converting the whole region first cost more than the
    profile."""
    w = image.shape[1]
    out = np.empty(max(r1 - r0, 0))
    n = 0
    for y in range(r0, r1):
        left, right = _chord(y, w, cx, cy, radius, width_share)
        if right - left < 2:
            continue
        total = 0
        if green:
            for x in range(left, right):
                total += image[y, x, 1]
        else:
            for x in range(left, right):
                b, g, r = np.int32(image[y, x, 0]), np.int32(image[y, x, 1]), np.int32(image[y, x, 2])
                total += (b * 3735 + g * 19235 + r * 9798 + 16384) >> 15
        out[n] = total / (right - left)
        n += 1
    return out[:n]


@njit(cache=True)
def halo_band_means(region, r0, c0, cx, cy, radius, near, far, cap):
    """Each row's mean of the pixels of ``region`` (the frame's rows from ``r0``,
    columns from ``c0``) that lie ``near`` to ``far`` px beyond the circle's edge
    along the row, on either side, and below ``cap``; NaN for a row with none."""
    rows, w = region.shape
    out = np.empty(rows)
    for i in range(rows):
        chord = math.sqrt(max(radius * radius - (r0 + i - cy) ** 2, 0.0))
        total = 0.0
        count = 0
        for side in (-1.0, 1.0):
            a, b = cx + side * (chord + near) - c0, cx + side * (chord + far) - c0
            for x in range(max(int(math.ceil(min(a, b))), 0), min(int(math.floor(max(a, b))), w - 1) + 1):
                if region[i, x] < cap:
                    total += region[i, x]
                    count += 1
        out[i] = total / count if count else np.nan
    return out


@njit(cache=True)
def levels_and_detrended(prof, lo_index, hi_index, basis):
    """The profile's low and high levels (its sorted values at ``lo_index`` and
    ``hi_index``) and the profile less its projection on ``basis`` (n × 3,
    orthonormal: a quadratic baseline)."""
    srt = np.sort(prof)
    n = prof.size
    coef = np.zeros(3)
    for j in range(3):
        for i in range(n):
            coef[j] += basis[i, j] * prof[i]
    y = np.empty(n)
    for i in range(n):
        y[i] = prof[i] - (basis[i, 0] * coef[0] + basis[i, 1] * coef[1] + basis[i, 2] * coef[2])
    return srt[lo_index], srt[hi_index], y


@njit(cache=True)
def harmonic_peak(spectrum, n, size, aliased):
    """The frequency (cycles per row) of the peak of the harmonic-weighted
    periodogram (bin k's power + 1/2 of bin 2k's + 1/3 of bin 3k's) over 1/n … 0.45
    cycles per row, refined by a parabola through the peak bin of the plain power;
    -1 when fewer than 3 bins are in that range. With ``aliased``, a harmonic past
    the Nyquist limit counts at the bin the rows fold it to (as the fit counts it).

    ``spectrum`` is the rFFT of the profile (``n`` values) zero-padded to ``size``.
    """
    m = spectrum.size
    power = np.empty(m)
    for k in range(m):
        z = spectrum[k]
        power[k] = (z.real * z.real + z.imag * z.imag) / n
    lowest = 1.0 / n
    best = -1
    best_value = -np.inf
    usable = 0
    for k in range(m):
        f = k / size
        if not (f >= lowest and f <= 0.45):
            continue
        usable += 1
        value = power[k]
        for h, weight in ((2, 0.5), (3, 1.0 / 3.0)):
            j = h * k
            if j >= m and aliased:
                j = j % size
                if j >= m:
                    j = size - j
            if j < m:
                value += weight * power[j]
        if value > best_value:
            best_value, best = value, k
    if usable < 3:
        return -1.0
    f = best / size
    if 0 < best < m - 1:
        a, b, c = power[best - 1], power[best], power[best + 1]
        denom = a - 2 * b + c
        if denom < 0:
            f += min(1.0, max(-1.0, 0.5 * (a - c) / denom)) * (1.0 / size)
    return f


@njit(cache=True)
def _solve_in_place(a, b):
    """``a @ x = b`` by Gaussian elimination with partial pivoting (``a``, ``b`` overwritten)."""
    m = b.size
    for col in range(m):
        pivot = col
        for row in range(col + 1, m):
            if abs(a[row, col]) > abs(a[pivot, col]):
                pivot = row
        if pivot != col:
            for j in range(m):
                a[col, j], a[pivot, j] = a[pivot, j], a[col, j]
            b[col], b[pivot] = b[pivot], b[col]
        for row in range(col + 1, m):
            factor = a[row, col] / a[col, col]
            if factor != 0.0:
                for j in range(col, m):
                    a[row, j] -= factor * a[col, j]
                b[row] -= factor * b[col]
    for col in range(m - 1, -1, -1):
        s = b[col]
        for j in range(col + 1, m):
            s -= a[col, j] * b[j]
        b[col] = s / a[col, col]
    return b


@njit(cache=True)
def explained_variance(y, basis, freqs, aliased, dropped=0):
    """Variance of ``y`` that the quadratic ``basis`` (n × 3) plus a 3-harmonic series
    explains, for each frequency of ``freqs`` (cycles per row), by the normal
    equations with a 1e-9 ridge. Harmonics at or above the Nyquist limit are left out
    unless ``aliased``: sampled by the rows, a harmonic past it is still a regular
    (folded) series, which a short period's pulse train needs, but the two extra
    pairs would overfit a short profile. ``dropped`` (a mask: 1 the 2nd harmonic, 2
    the 3rd) leaves harmonics out at every frequency (:func:`colliding_harmonics`)."""
    n = y.size
    out = np.empty(freqs.size)
    a = np.empty((9, n))
    normal = np.empty((9, 9))
    aty = np.empty(9)
    for q in range(freqs.size):
        f = freqs[q]
        for i in range(n):
            a[0, i], a[1, i], a[2, i] = basis[i, 0], basis[i, 1], basis[i, 2]
            phase = (2 * np.pi) * f * i
            c1, s1 = math.cos(phase), math.sin(phase)
            c2, s2 = c1 * c1 - s1 * s1, 2.0 * c1 * s1
            a[3, i], a[6, i] = c1, s1
            a[4, i], a[7, i] = c2, s2
            a[5, i], a[8, i] = c2 * c1 - s2 * s1, s2 * c1 + c2 * s1
        for k, cos_row, sin_row in ((2, 4, 7), (3, 5, 8)):
            if (k * f >= 0.5 and not aliased) or dropped & (k - 1):
                a[cos_row, :] = 0.0
                a[sin_row, :] = 0.0
        for r in range(9):
            s = 0.0
            for i in range(n):
                s += a[r, i] * y[i]
            aty[r] = s
            for c in range(r, 9):
                s = 0.0
                for i in range(n):
                    s += a[r, i] * a[c, i]
                normal[r, c] = s
                normal[c, r] = s
            normal[r, r] += 1e-9
        coef = _solve_in_place(normal, aty.copy())
        total = 0.0
        for r in range(9):
            total += coef[r] * aty[r]
        out[q] = total
    return out


@njit(cache=True)
def _folded(f):
    """Where the rows fold a frequency (cycles per row) to: 0 … 0.5."""
    return abs(f - math.floor(f + 0.5))


@njit(cache=True)
def colliding_harmonics(f, n, aliased):
    """The harmonics (a mask: 1 the 2nd, 2 the 3rd) that the rows fold onto a lower
    one's frequency, within the 1/``n`` a profile of ``n`` rows resolves: near a
    period of 3 rows the 2nd folds onto the fundamental, near 4 the 3rd, near 5 the
    3rd onto the 2nd. A harmonic there is not told apart from the lower one, and a
    frequency whose folded harmonic lands on the profile's fundamental fits it as
    well as that fundamental does (a 4.06-row period read as 3.99)."""
    dropped = 0
    if aliased:
        for k in (2, 3):
            for j in range(1, k):
                if abs(_folded(k * f) - _folded(j * f)) < 1.0 / n:
                    dropped |= k - 1
    return dropped


@njit(cache=True)
def refine_frequency(y, basis, f, offsets, aliased):
    """The frequency on the grid ``f · offsets`` (refined by a parabola between grid
    points) whose 3-harmonic series explains most of ``y``, the variance it explains,
    the most half of any grid frequency explains (for the subharmonic check) and
    ``y``'s total variance (``aliased``: as for :func:`explained_variance`)."""
    steps = offsets.size
    freqs = np.empty(2 * steps)
    for i in range(steps):
        freqs[i] = f * offsets[i]
        freqs[steps + i] = 0.5 * freqs[i]
    explained = np.empty(2 * steps)
    explained[:steps] = explained_variance(y, basis, freqs[:steps], aliased, colliding_harmonics(f, y.size, aliased))
    explained[steps:] = explained_variance(
        y, basis, freqs[steps:], aliased, colliding_harmonics(0.5 * f, y.size, aliased)
    )
    half = explained[steps:].max()
    best = 0
    for i in range(1, steps):
        if explained[i] > explained[best]:
            best = i
    total = 0.0
    for i in range(y.size):
        total += y[i] * y[i]
    if 0 < best < steps - 1:
        lo, mid, hi = explained[best - 1], explained[best], explained[best + 1]
        curve = lo - 2 * mid + hi
        if curve < 0:
            shift = 0.5 * (lo - hi) / curve
            return freqs[best] + shift * (freqs[1] - freqs[0]), mid - 0.25 * (lo - hi) * shift, half, total
    return freqs[best], explained[best], half, total


@njit(cache=True)
def duty_and_squareness(prof, span, lo, hi):
    """Share of the first ``span`` rows above the middle of lo … hi, and share of all
    rows in the profile's bottom or top fifth of that range."""
    mid = 0.5 * (lo + hi)
    above = 0
    for i in range(min(span, prof.size)):
        if prof[i] > mid:
            above += 1
    scale = max(hi - lo, 1e-6)
    square = 0
    for i in range(prof.size):
        z = (prof[i] - lo) / scale
        if z < 0.2 or z > 0.8:
            square += 1
    return above / min(span, prof.size), square / prof.size


@njit(cache=True)
def midline_crossings(prof, lo, hi, hysteresis):
    """How many times the profile crosses the middle of lo … hi, counting a crossing
    only once it is ``hysteresis`` of that range past the middle (noise does not chatter)."""
    mid = 0.5 * (lo + hi)
    band = hysteresis * max(hi - lo, 1e-6)
    state = 0  # -1 below, +1 above, 0 not yet either
    count = 0
    for i in range(prof.size):
        v = prof[i]
        if v > mid + band:
            if state == -1:
                count += 1
            state = 1
        elif v < mid - band:
            if state == 1:
                count += 1
            state = -1
    return count


@njit(cache=True)
def quadratic_basis(n):
    """An orthonormal basis (n × 3, n ≥ 3) of a quadratic over ``n`` rows: the discrete
    Gram polynomials of ``t = linspace(-1, 1, n)`` (1, t, t² less its mean: t is
    symmetric, so t² is orthogonal to t already), which span what a QR of
    [1, t, t²] spans, in closed form."""
    q = np.empty((n, 3))
    t = np.empty(n)
    step = 2.0 / (n - 1) if n > 1 else 0.0
    tt = 0.0
    t2 = 0.0
    for i in range(n):
        t[i] = -1.0 + i * step if i < n - 1 else 1.0
        tt += t[i] * t[i]
    mean2 = tt / n
    for i in range(n):
        q[i, 0] = 1.0 / math.sqrt(n)
        q[i, 1] = t[i] / math.sqrt(tt) if tt > 0 else 0.0
        q[i, 2] = t[i] * t[i] - mean2
        t2 += q[i, 2] * q[i, 2]
    for i in range(n):
        q[i, 2] = q[i, 2] / math.sqrt(t2) if t2 > 0 else 0.0
    return q


@njit(cache=True)
def rows_within(cy, radius, reach, height):
    """The frame rows [first, end) within ``reach`` of the radius from the centre."""
    return max(0, int(math.ceil(cy - reach * radius))), min(height, int(math.floor(cy + reach * radius)) + 1)


@njit(cache=True)
def _profile_window(h, w, cx, cy, radius, width_share, reach):
    """The rows [r0, r1) within ``reach`` of the radius from the centre, and the
    columns [c0, c1) of the circle's widest chord (a pixel more each side, against
    rounding), in a frame of h × w pixels."""
    r0, r1 = rows_within(cy, radius, reach, h)
    c0 = min(w, max(0, int(math.floor(cx - width_share * radius)) - 1))
    c1 = min(w, max(0, int(math.ceil(cx + width_share * radius)) + 2))
    return r0, r1, c0, c1


@njit(cache=True)
def gray_row_profile(gray, cx, cy, radius, width_share, reach):
    """:func:`chord_means` of a gray frame over the rows within ``reach`` of the
    radius (see :func:`_profile_window`), and the first of those rows; an empty
    profile when the circle leaves no rows or columns."""
    h, w = gray.shape
    r0, r1, c0, c1 = _profile_window(h, w, cx, cy, radius, width_share, reach)
    if r1 - r0 < 1 or c1 - c0 < 2:
        return np.empty(0), r0
    return chord_means(gray[r0:r1, c0:c1], r0, c0, w, cx, cy, radius, width_share), r0


@njit(cache=True)
def colour_row_profile(image, green, cx, cy, radius, width_share, reach):
    """:func:`gray_row_profile` of a colour frame, its pixels converted as they are
    averaged (:func:`chord_means_colour`)."""
    h, w = image.shape[0], image.shape[1]
    r0, r1, c0, c1 = _profile_window(h, w, cx, cy, radius, width_share, reach)
    if r1 - r0 < 1 or c1 - c0 < 2:
        return np.empty(0), r0
    return chord_means_colour(image, green, r0, r1, cx, cy, radius, width_share), r0


@njit(cache=True)
def stripe_levels(prof, first, cy, radius, height, clipped_reach, model_reach, saturated, hysteresis):
    """The rows of a row profile (its first row ``first``) that the reading uses, and
    their levels: a profile reaching ``saturated`` keeps only its rows within
    ``clipped_reach`` of the radius, and its sensor model those within ``model_reach``
    (each as Python slices them). Returns the rows' count, the
    model's rows (start and end in ``prof``, first frame row), the rows' start in
    ``prof``, their levels at 5 % and 95 % (the index of the latter rounded half to
    even, as Python rounds), the rows less their quadratic baseline
    (:func:`quadratic_basis`), and how often they cross the middle of the levels
    (:func:`midline_crossings`)."""
    size = prof.size
    start, end, model_start, model_end, model_first = 0, size, 0, size, first
    peak = -np.inf
    for i in range(size):
        peak = max(peak, prof[i])
    if size and peak >= saturated:
        r0, r1 = rows_within(cy, radius, clipped_reach, height)
        w0, w1 = rows_within(cy, radius, model_reach, height)
        start, end = min(max(r0 - first, 0), size), min(max(r1 - first, 0), size)
        model_start, model_end = min(max(w0 - first, 0), size), min(max(w1 - first, 0), size)
        model_first = w0
    n = max(end - start, 0)
    if n < 3:
        return n, model_start, model_end, model_first, start, 0.0, 0.0, np.empty(0), 0
    rows = prof[start : start + n]
    lo, hi, y = levels_and_detrended(rows, int(0.05 * (n - 1)), int(np.rint(0.95 * (n - 1))), quadratic_basis(n))
    crossings = midline_crossings(rows, lo, hi, hysteresis)
    return n, model_start, model_end, model_first, start, lo, hi, y, crossings


@njit(cache=True)
def stripe_period(y, aliased, offsets, least_periods, octave_min_periods, octave_share, peak_max):
    """The period search of a detrended profile ``y``, in one call: the
    harmonic-weighted periodogram's peak on a grid 8 times finer than 1/n (the
    profile's rFFT zero-padded; :func:`harmonic_peak`), refined by the 3-harmonic
    fit (:func:`refine_frequency`),
    then, with ``octave_min_periods`` periods or more in view, moved an octave where
    that leaves at most ``octave_share`` of the other's unexplained variance
    (half the frequency; or twice it, where the rows fold it above the peak search's
    ``peak_max`` cycles a row). Returns the frequency (cycles a row; -1 when the
    band holds too few bins, or its peak as found when under ``least_periods``
    periods), the variance its fit explains, the most half of it explains, ``y``'s
    variance, and whether the fit ran (the three variances are 0 when not)."""
    n = y.size
    size = 1 << int(math.ceil(math.log2(8 * n)))
    f = harmonic_peak(np.fft.rfft(y, size), n, size, aliased)
    if f < 0 or f * n < least_periods:
        return f, 0.0, 0.0, 0.0, False
    basis = quadratic_basis(n)
    f, explained, half, total = refine_frequency(y, basis, f, offsets, aliased)
    if f * n < octave_min_periods:
        return f, explained, half, total, True
    left = total - explained
    if total - half < octave_share * left:
        g, g_explained, g_half, _ = refine_frequency(y, basis, 0.5 * f, offsets, aliased)
        return g, g_explained, g_half, total, True
    # Twice a frequency, where the rows fold it to, is no better than it when the peak
    # search could have returned it (its 2nd harmonic is that frequency); only one
    # above the search's limit may be (its refinement's grid kept below 0.5, where
    # the 2nd harmonic folds onto the baseline's constant).
    twice = abs(2.0 * f - np.rint(2.0 * f))
    if peak_max < twice and twice * offsets[-1] < 0.5:
        g, g_explained, g_half, _ = refine_frequency(y, basis, twice, offsets, aliased)
        if total - g_explained < octave_share * left:
            return g, g_explained, g_half, total, True
    return f, explained, half, total, True


def warm_up() -> None:
    """Compile (or load from the on-disk cache) every kernel the reading calls, with
    the argument types it calls them with, on tiny inputs."""
    n = 12
    prof, first = gray_row_profile(np.zeros((n, 8), np.uint8), 4.0, 6.0, 5.0, 0.6, 0.92)
    for channels in (3, 4):  # BGR and BGRA frames
        colour_row_profile(np.zeros((n, 8, channels), np.uint8), False, 4.0, 6.0, 5.0, 0.6, 0.92)
    prof = np.arange(float(n))
    _, _, _, _, _, lo, hi, y, _ = stripe_levels(prof, first, 6.0, 5.0, n, 0.8, 0.92, 235.0, 0.15)
    stripe_period(y, False, np.ones(5), 1.6, 6.0, 0.5, 0.45)
    refine_frequency(y, quadratic_basis(n), 0.25, np.ones(5), False)  # the dip train's refit
    duty_and_squareness(prof, 2, lo, hi)
    one = np.ones(1)
    fit_bloomed(np.minimum(prof, 0.5 * n), 1.0, 0.5 * n, 0.5 * n, float(n), 4.0, 0.0, np.zeros(1), one, one, 1, 1, 0, n)
    fit_pulse_train(prof, 1.0, 4.0, np.zeros(1), one, 1, 1)
    rows_within(6.0, 5.0, 0.9, n)
    block = np.zeros((n, 8), np.uint8)
    for region in (block, block[:, 1:]):  # a converted region, and a gray frame's view
        halo_band_means(region, 0, 0, 4.0, 6.0, 2.0, 1.0, 3.0, 235.0)


# --- Bloom-aware fit of a clipped profile (detection.fingerprint._bloomed_period) ---
# Parameters, in this order: period, phase, on time (rows), on level and floor (DN),
# bloom share and width (rows), diffuser fall-off (share at the rim), blur (rows).
BLOOM_PARAMS = 9
PSF_HALO = 8  # rows: 3.2 σ of the widest blur the fit allows (2.5 rows)
BLOOM_HALO = 16  # rows: 3.2 σ of the widest bloom it allows (5 rows)
WHOLE_SENSOR = (-(1 << 30), 1 << 30)  # profile rows: a node the frame's edge does not cut


@njit(cache=True)
def _on_time(x, period, phase, on):
    """Rows of light from a pulse train (``on`` rows every ``period``, the first at
    ``phase``) up to row ``x``, less a constant: the integral whose differences give
    each row's exposure-window mean."""
    k = math.floor((x - phase) / period)
    return k * on + min(max(x - phase - k * period, 0.0), on)


@njit(cache=True)
def _window_mean(y, exposure, period, phase, on):
    """Row ``y``'s mean of the pulse train over its exposure window (``exposure`` rows)."""
    return (_on_time(y + exposure, period, phase, on) - _on_time(y, period, phase, on)) / exposure


@njit(cache=True)
def _gauss_taps(sigma, halo, taps):
    """Normalised Gaussian weights of ``sigma`` rows over ±3.2 σ (at most ±halo) into
    ``taps`` (2·halo + 2 values: the weights, then the σ they are for, so that the
    Jacobian's steps in other parameters reuse them); returns that half width."""
    half = min(halo, int(math.ceil(3.2 * sigma)))
    if taps[taps.size - 1] == sigma:
        return half
    total = 0.0
    for k in range(-half, half + 1):
        w = math.exp(-0.5 * (k / sigma) ** 2)
        taps[k + half] = w
        total += w
    for k in range(2 * half + 1):
        taps[k] /= total
    taps[taps.size - 1] = sigma
    return half


@njit(cache=True)
def bloom_model(p, n, exposure, full, centre, radius, out, source, blurred, psf_taps, bloom_taps, sensor):
    """The profile (``n`` rows, into ``out``) a PWM light far over full scale leaves:
    each row's exposure-window mean of the pulse train times the on level (less the
    diffuser's fall-off towards the rim, and dark beyond the disk's ``radius`` from
    row ``centre``) over the floor, blurred by the optics, its excess over ``full``
    spread along the column by the bloom's Gaussian, and clipped at ``full``.
    ``source``, ``blurred`` and the taps are work arrays (n + 2·(both halos) and
    n + 2·BLOOM_HALO rows; 2·halo + 2 values, the last -1 before their first use);
    ``sensor`` holds the sensor's first and end rows in profile rows: the optics see
    the light beyond the frame's edge, but no charge spills from rows that are not
    on the sensor (a node cut by the edge)."""
    period, phase, on, level, floor = p[0], p[1], p[2], p[3], p[4]
    share, bloom_sigma, falloff, blur = p[5], p[6], p[7], p[8]
    lead = PSF_HALO + BLOOM_HALO  # source row i is profile row i - lead
    psf_half = _gauss_taps(blur, PSF_HALO, psf_taps)
    bloom_half = _gauss_taps(bloom_sigma, BLOOM_HALO, bloom_taps)
    reach = psf_half + bloom_half  # only the rows the two blurs reach are computed
    for y in range(-reach, n + reach):
        if abs(y - centre) > radius:
            source[y + lead] = floor
            continue
        u = (y - centre) / radius
        source[y + lead] = floor + level * (1.0 - falloff * u * u) * _window_mean(y, exposure, period, phase, on)
    for y in range(-bloom_half, n + bloom_half):  # blurred row y + BLOOM_HALO is profile row y
        s = 0.0
        for k in range(-psf_half, psf_half + 1):
            s += psf_taps[k + psf_half] * source[y + lead + k]
        blurred[y + BLOOM_HALO] = s
    # Each row's excess once, into the source's rows (read no more): none off the sensor.
    excess = source
    for y in range(-bloom_half, n + bloom_half):
        on_sensor = sensor[0] <= y < sensor[1]
        excess[y + BLOOM_HALO] = max(blurred[y + BLOOM_HALO] - full, 0.0) if on_sensor else 0.0
    for i in range(n):
        spill = 0.0
        for k in range(-bloom_half, bloom_half + 1):
            spill += bloom_taps[k + bloom_half] * excess[i + BLOOM_HALO + k]
        out[i] = min(full, blurred[i + BLOOM_HALO] + share * spill)


@njit(cache=True)
def bloom_work(n, sensor_first=WHOLE_SENSOR[0], sensor_end=WHOLE_SENSOR[1]):
    """:func:`bloom_model`'s work arrays for a profile of ``n`` rows: the source and
    blurred rows, the two blurs' taps (their σ slot -1: none computed yet), and the
    sensor's rows (profile rows ``sensor_first`` … ``sensor_end``; all, by default)."""
    return (
        np.empty(n + 2 * (PSF_HALO + BLOOM_HALO)),
        np.empty(n + 2 * BLOOM_HALO),
        np.full(2 * PSF_HALO + 2, -1.0),
        np.full(2 * BLOOM_HALO + 2, -1.0),
        np.array([sensor_first, sensor_end], dtype=np.int64),
    )


# --- Pulse-train fit of a short profile below full scale (detection.fingerprint._pulse_train_period) ---
# Parameters: period, phase, on time (rows), then the envelope's quadratic (its level
# at the profile's middle, slope and curvature over the half length) and the floor (DN).
PULSE_PARAMS = 7


@njit(cache=True)
def pulse_train_model(p, n, exposure, out):
    """The profile (``n`` rows, into ``out``) a PWM light leaves below full scale: each
    row's exposure-window mean of the pulse train, times a quadratic envelope (the
    diffuser's fall-off, a halo), over a floor. The optics blur the disk, not the
    stripes: the rows take their light one after another at the sensor."""
    period, phase, on, level, slope, curve, floor = p[0], p[1], p[2], p[3], p[4], p[5], p[6]
    half = 0.5 * n
    for y in range(n):
        t = (y - half) / half
        out[y] = floor + (level + slope * t + curve * t * t) * _window_mean(y, exposure, period, phase, on)


@njit(cache=True)
def _residuals(p, prof, exposure, full, centre, radius, out, work):
    # The parameters' count tells the model: the pulse train's 7, or the bloomed one's 9.
    if p.size == PULSE_PARAMS:
        pulse_train_model(p, prof.size, exposure, out)
    else:
        bloom_model(p, prof.size, exposure, full, centre, radius, out, work[0], work[1], work[2], work[3], work[4])
    cost = 0.0
    for i in range(prof.size):
        out[i] -= prof[i]
        cost += out[i] * out[i]
    return cost


@njit(cache=True)
def _clamp(p, lo, hi):
    for j in range(p.size):
        p[j] = min(max(p[j], lo[j]), hi[j])


@njit(cache=True)
def _levenberg_marquardt(p, prof, exposure, full, centre, radius, lo, hi, scale, iterations, work):
    """Improve ``p`` (in place, kept within lo … hi) by up to ``iterations`` damped
    Gauss-Newton steps on the profile's squared residuals (forward-difference
    Jacobian, steps of 1e-4 of ``scale``); returns the cost (sum of squares)."""
    n = prof.size
    m = p.size
    out = np.empty(n)
    jac = np.empty((m, n))
    res = np.empty(n)
    trial = np.empty(m)
    normal = np.empty((m, m))
    grad = np.empty(m)
    cost = _residuals(p, prof, exposure, full, centre, radius, res, work)
    damping = 1e-3
    for _ in range(iterations):
        for j in range(m):
            trial[:] = p
            step = 1e-4 * scale[j]
            trial[j] += step
            _residuals(trial, prof, exposure, full, centre, radius, out, work)
            for i in range(n):
                jac[j, i] = (out[i] - res[i]) / step
        for r in range(m):
            s = 0.0
            for i in range(n):
                s += jac[r, i] * res[i]
            grad[r] = s
            for c in range(r, m):
                s = 0.0
                for i in range(n):
                    s += jac[r, i] * jac[c, i]
                normal[r, c] = s
                normal[c, r] = s
        improved = False
        for _attempt in range(6):
            a = normal.copy()
            for r in range(m):
                a[r, r] += damping * normal[r, r] + 1e-12
            delta = _solve_in_place(a, -grad.copy())
            for j in range(m):
                trial[j] = p[j] + delta[j]
            _clamp(trial, lo, hi)
            new_cost = _residuals(trial, prof, exposure, full, centre, radius, out, work)
            if new_cost < cost:
                improved = True
                break
            damping *= 4.0
        if not improved:
            break
        gain = cost - new_cost
        p[:] = trial
        res[:] = out
        cost = new_cost
        damping = max(damping / 3.0, 1e-7)
        if gain < 1e-7 * cost + 1e-9:
            break
    return cost


@njit(cache=True)
def _fit_from_starts(starts, prof, exposure, full, centre, radius, lo, hi, scale, first_iterations, iterations, work):
    """Every start (a row of ``starts``) gets ``first_iterations`` steps, the best one
    (the first of equals) continues for ``iterations``; returns it and its cost."""
    best = np.empty(starts.shape[1])
    best_cost = np.inf
    p = np.empty(starts.shape[1])
    for s in range(starts.shape[0]):
        p[:] = starts[s]
        cost = _levenberg_marquardt(p, prof, exposure, full, centre, radius, lo, hi, scale, first_iterations, work)
        if cost < best_cost:
            best_cost = cost
            best[:] = p
    best_cost = _levenberg_marquardt(best, prof, exposure, full, centre, radius, lo, hi, scale, iterations, work)
    return best, best_cost


@njit(cache=True)
def fit_bloomed(
    prof,
    exposure,
    full,
    centre,
    radius,
    period,
    floor,
    phases,
    duties,
    levels,
    first_iterations,
    iterations,
    sensor_first,
    sensor_end,
):
    """The bloom-aware model (:func:`bloom_model`) fitted to a clipped profile by least
    squares, from a start at each phase (share of ``period``), duty and on level
    (times ``full``): every start gets ``first_iterations`` steps, the best one
    continues for ``iterations``. The sensor's rows are ``sensor_first`` …
    ``sensor_end`` (profile rows).
    Returns the parameters (period within ±10 % of ``period``) and the cost."""
    lo = np.array([0.9 * period, -2.0 * period, 0.02 * period, 0.3 * full, -20.0, 0.0, 0.3, 0.0, 0.1])
    hi = np.array([1.1 * period, 3.0 * period, 0.98 * period, 100.0 * full, full, 1.0, 5.0, 0.4, 2.5])
    scale = np.array([period, period, period, full, full, 1.0, 1.0, 1.0, 1.0])
    starts = np.empty((phases.size * duties.size * levels.size, BLOOM_PARAMS))
    k = 0
    for phase in phases:
        for duty in duties:
            for level in levels:
                starts[k] = (period, phase * period, duty * period, level * full, floor, 0.2, 2.0, 0.1, 0.8)
                k += 1
    return _fit_from_starts(
        starts,
        prof,
        exposure,
        full,
        centre,
        radius,
        lo,
        hi,
        scale,
        first_iterations,
        iterations,
        bloom_work(prof.size, sensor_first, sensor_end),
    )


@njit(cache=True)
def fit_pulse_train(prof, exposure, period, phases, duties, first_iterations, iterations):
    """The pulse-train model (:func:`pulse_train_model`) fitted to a profile by least
    squares, from a start at each phase (share of ``period``) and duty, as
    :func:`fit_bloomed` does. Returns the parameters (period within ±10 % of
    ``period``) and the cost."""
    span = max(prof.max() - prof.min(), 1.0)
    lo = np.array([0.9 * period, -2.0 * period, 0.02 * period, 0.0, -10.0 * span, -10.0 * span, -50.0])
    hi = np.array([1.1 * period, 3.0 * period, 0.98 * period, 10.0 * span, 10.0 * span, 10.0 * span, 255.0])
    scale = np.array([period, period, period, span, span, span, span])
    starts = np.empty((phases.size * duties.size, PULSE_PARAMS))
    k = 0
    for phase in phases:
        for duty in duties:
            starts[k] = (period, phase * period, duty * period, span, 0.0, 0.0, prof.min())
            k += 1
    # The bloom model's work arrays go unused, but keep _levenberg_marquardt's one signature.
    return _fit_from_starts(
        starts, prof, exposure, 0.0, 0.0, 0.0, lo, hi, scale, first_iterations, iterations, bloom_work(1)
    )
