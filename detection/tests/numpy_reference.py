"""The NumPy implementations the compiled kernels (:mod:`detection.detectors.kernels`,
:mod:`detection.fingerprint_kernels`) replaced, kept as references for
``test_kernels.py``: same maths, written as whole-array NumPy calls."""

from __future__ import annotations

import math

import cv2
import numpy as np

from detection.detectors.circles import Fit
from detection.fingerprint_kernels import WHOLE_SENSOR


def baseline(n: int) -> np.ndarray:
    """An orthonormal basis (n × 3) of a quadratic over ``n`` rows, by QR (the kernels'
    closed-form basis, :func:`~detection.fingerprint_kernels.quadratic_basis`, spans
    the same)."""
    t = np.linspace(-1.0, 1.0, n)
    q, _ = np.linalg.qr(np.column_stack([np.ones(n), t, t * t]))
    return q


SQRT_2PI = math.sqrt(2.0 * math.pi)


def disk_area_in_frame_reference(cx: float, cy: float, r: float, w: int, h: int) -> float:
    """Area of the disk inside the frame, summed row by row."""
    ys = np.arange(max(0, int(cy - r)), min(h, int(cy + r) + 1)) + 0.5
    half = np.sqrt(np.maximum(r * r - (ys - cy) ** 2, 0.0))
    return float(np.maximum(np.minimum(cx + half, w) - np.maximum(cx - half, 0.0), 0.0).sum())


def _solve_symmetric3(a, b, c, d, e, f, v0, v1, v2) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Solve the symmetric systems ``[[a, b, c], [b, d, e], [c, e, f]] @ x = v`` given
    element-wise (arrays, one system per element) by the adjugate; also returns
    where a system is regular. Closed form: a batched LAPACK call costs more at
    this size, and a singular system would fail the whole batch."""
    adj00, adj01, adj02 = d * f - e * e, c * e - b * f, b * e - c * d
    adj11, adj12, adj22 = a * f - c * c, b * c - a * e, a * d - b * b
    det = a * adj00 + b * adj01 + c * adj02
    regular = np.abs(det) >= 1e-12
    inv = 1.0 / np.where(regular, det, 1.0)
    x = (adj00 * v0 + adj01 * v1 + adj02 * v2) * inv
    y = (adj01 * v0 + adj11 * v1 + adj12 * v2) * inv
    z = (adj02 * v0 + adj12 * v1 + adj22 * v2) * inv
    return x, y, z, regular


def fit_circles_reference(xs: np.ndarray, ys: np.ndarray, group: np.ndarray, count: int, iterations: int = 1) -> list:
    """Robust circles through ``count`` groups of points at once (``group[i]`` names
    point i's group): Kåsa start, then ``iterations`` IRLS Gauss–Newton steps on the
    geometric distance with Tukey weights. On the bench presets a second step found
    no more nodes and let more fixtures pass as circles, so one is the default.

    Per-group sums are taken several at a time by one ``np.add.reduceat`` over the
    points sorted by group, since the arithmetic on a few hundred points costs
    less than the calls that do it.
    """
    if xs.size == 0:
        return [None] * count
    if (group[1:] < group[:-1]).any():
        order = np.argsort(group, kind="stable")
        xs, ys, group = xs[order], ys[order], group[order]
    sizes = np.bincount(group, minlength=count)
    starts = np.cumsum(sizes) - sizes
    present = np.flatnonzero(sizes)

    everyone = present.size == count
    firsts = starts[present]

    def gsums(*values: np.ndarray) -> np.ndarray:
        """Each of ``values`` summed per group: an array (len(values), count)."""
        sums = np.add.reduceat(np.array(values), firsts, axis=1)
        if everyone:
            return sums
        out = np.zeros((len(values), count))
        out[:, present] = sums
        return out

    safe = np.maximum(sizes, 1)
    mean = gsums(xs, ys) / safe  # (2, count)
    p = np.array([xs, ys]) - mean[:, group]  # points about their group's centroid
    x, y = p
    z = x * x + y * y
    # Kåsa: z = 2a·x + 2b·y + c by least squares; about the group's centroid
    # Σx = Σy = 0, so c is the mean of z and (a, b) solve a 2×2 system.
    sxx, sxy, syy, sxz, syz, sz = gsums(x * x, x * y, y * y, x * z, y * z, z)
    det = sxx * syy - sxy * sxy
    ok = (sizes >= 5) & (np.abs(det) >= 1e-12)
    inv = 0.5 / np.where(ok, det, 1.0)
    centre = np.array([(syy * sxz - sxy * syz) * inv, (sxx * syz - sxy * sxz) * inv])
    r2 = sz / safe + (centre * centre).sum(axis=0)
    ok &= np.isfinite(r2) & (r2 > 0)
    r = np.sqrt(np.where(ok, r2, 1.0))
    middle = np.minimum(starts + sizes // 2, xs.size - 1)
    for it in range(iterations):
        offset = p - centre[:, group]
        d = np.sqrt((offset * offset).sum(axis=0)) + 1e-9
        res = d - r[group]
        absres = np.abs(res)
        if it == 0:
            # Clean outlines everywhere (under 3 % of points off by more than a pixel or
            # 3 % of the radius): the algebraic fit is already the geometric one.
            (off,) = gsums((absres > np.maximum(1.0, 0.03 * r)[group]).astype(np.float64))
            if bool((off[ok] <= 0.03 * sizes[ok]).all()):
                break
        # Per-group median of |res|: sort within groups (one sort of |res| offset by
        # group, as the points are sorted by group), take the middle element.
        span = float(absres.max()) + 1.0
        med = np.sort(absres + group * span)[middle] - group[middle] * span
        c = 4.685 * np.maximum(0.5, 1.4826 * med)[group]
        u = res / c
        w = np.where(absres < c, (1.0 - u * u) ** 2, 0.0)
        # Gauss–Newton on the distance d - r, whose gradient is (j, -1), j = -offset/d.
        j = offset / -d
        wj = w * j
        wjx, wjy = wj
        sxx, sxy, syy, sx, sy, sw, bx, by, br = gsums(
            wjx * j[0], wjx * j[1], wjy * j[1], wjx, wjy, w, wjx * res, wjy * res, w * res
        )
        step_x, step_y, step_r, regular = _solve_symmetric3(sxx, sxy, -sx, syy, -sy, sw, -bx, -by, br)
        moving = ok & regular
        step = np.where(moving, np.array([step_x, step_y, step_r]), 0.0)
        centre = centre + step[:2]
        r = r + step[2]
        ok &= np.isfinite(r) & (r > 0)
        r = np.where(ok, r, 1.0)
        if float(np.abs(step).max()) < 1e-3:
            break
    offset = p - centre[:, group]
    res = np.sqrt((offset * offset).sum(axis=0)) - r[group]
    inl = np.abs(res) < np.maximum(1.5, 0.06 * r)[group]
    n_in, sq = gsums(inl.astype(np.float64), np.where(inl, res * res, 0.0))
    (cx, cy), (mx, my) = centre, mean
    fits: list[Fit | None] = []
    for k in range(count):
        if not ok[k] or n_in[k] == 0:
            fits.append(None)
            continue
        rms = math.sqrt(sq[k] / n_in[k])
        fits.append(
            Fit(float(cx[k] + mx[k]), float(cy[k] + my[k]), float(r[k]), rms, float(n_in[k] / sizes[k]), int(sizes[k]))
        )
    return fits


def rim_points_reference(flats, boxes, min_contrast, w, step, cut=0.5):
    """Rim points of candidate windows (``flats``: each window's smoothed, masked
    levels, raveled; ``boxes``: (x0, y0, width, height, local)): peaks, xs, ys, blur, group."""
    box = np.array(boxes, np.float64)
    rows = box[:, 3].astype(np.intp)
    owner = np.arange(len(boxes)).repeat(rows)
    first_row = np.concatenate([[0], rows.cumsum()[:-1]])
    row_x0, width = box[owner, 0].astype(np.intp), box[owner, 2].astype(np.intp)
    row_y = np.arange(owner.size) - first_row[owner] + box[owner, 1].astype(np.intp)
    local = box[owner, 4].astype(np.float32)
    v = np.concatenate(flats)
    start = np.concatenate([[0], width.cumsum()[:-1]])
    end = start + width
    rowmax = np.maximum.reduceat(v, start)
    peaks = np.maximum.reduceat(rowmax, first_row)
    contrast = rowmax - local
    floor = np.maximum(min_contrast, 0.3 * (peaks[owner] - local))
    keep = contrast >= floor
    t = local + np.float32(cut) * contrast
    (above,) = (v >= t.repeat(width)).nonzero()
    first = above[np.minimum(above.searchsorted(start), above.size - 1)]
    last = above[np.maximum(above.searchsorted(end) - 1, 0)]
    lok = keep & (first > start) & (row_x0 + (first - 1 - start) > 0)
    rok = keep & (last < end - 1) & (row_x0 + (last + 1 - start) < w - 1)
    # Not where the run meets the mask (a neighbour set to the background exactly).
    lok &= v[np.maximum(first - 1, 0)] != local
    rok &= v[np.minimum(last + 1, v.size - 1)] != local
    ok = np.array([lok, rok]).T.ravel()
    below = np.array([first - 1, last + 1]).T.ravel()[ok]
    out = np.array([-np.ones_like(first), np.ones_like(first)]).T.ravel()[ok]
    row = np.arange(owner.size).repeat(2)[ok]
    level, lo, hi = t[row], start[row], end[row] - 1
    dark, lit = v[below], v[below - out]
    rise = np.maximum(lit - dark, 1e-6)
    xs = below - lo + row_x0[row] - out * np.minimum(np.maximum((level - dark) / rise, 0.0), 1.0)
    ys = row_y[row].astype(np.float64)
    steps = np.array([below - out * (step + 1), below + out * step])
    beyond = (steps < lo) | (steps > hi)
    inner, outer = np.where(beyond, local[row], v[np.minimum(np.maximum(steps, lo), hi)])
    blur = (inner - outer) / (np.maximum(rise, 1e-3) * SQRT_2PI)
    return peaks, xs, ys, blur, owner[row]


def rim_blur_reference(xs, blur, group, count, fit_cx, fit_r):
    """Per candidate, the upper median blur of its points with |x - cx| >= 0.7 r
    (all of them if none), or inf without points."""
    out = np.full(count, np.inf)
    for k in range(count):
        sel = group == k
        if not sel.any():
            continue
        b, x = blur[sel], xs[sel]
        square = ~((fit_r[k] > 0) & (np.abs(x - fit_cx[k]) < 0.7 * fit_r[k]))
        chosen = np.sort(b[square] if square.any() else b)
        out[k] = chosen[chosen.size // 2]
    return out


def own_mask_reference(label_img, labels, k, ox, oy, x0, y0, x1, y1, reach=0):
    """A candidate's pixels in a frame window, as 0/1, widened by ``reach`` px along rows."""
    lx0, ly0, lx1, ly1 = x0 // k, y0 // k, -(-x1 // k), -(-y1 // k)
    out = np.zeros((ly1 - ly0, lx1 - lx0), np.uint8)
    lh, lw = label_img.shape
    ox, oy = ox // k, oy // k
    ax0, ay0 = max(lx0, ox), max(ly0, oy)
    ax1, ay1 = min(lx1, ox + lw), min(ly1, oy + lh)
    if ax1 > ax0 and ay1 > ay0:
        window = label_img[ay0 - oy : ay1 - oy, ax0 - ox : ax1 - ox]
        out[ay0 - ly0 : ay1 - ly0, ax0 - lx0 : ax1 - lx0] = np.isin(window, labels)
    if reach > 0:
        out = cv2.dilate(out, np.ones((1, 2 * (-(-reach // k)) + 1), np.uint8))
    if k > 1:
        out = cv2.resize(out, (out.shape[1] * k, out.shape[0] * k), interpolation=cv2.INTER_NEAREST)
        out = out[y0 - ly0 * k : y0 - ly0 * k + (y1 - y0), x0 - lx0 * k : x0 - lx0 * k + (x1 - x0)]
    return out


def window_background_reference(roi, fallback):
    """The lower quarter of the window's border pixels."""
    border = np.concatenate([roi[0], roi[-1], roi[1:-1, 0], roi[1:-1, -1]])
    if border.size < 8:
        return fallback
    border.partition(border.size // 4)
    return float(border[border.size // 4])


def ellipse_amplitude_reference(xs, ys, cx, cy, r):
    dx, dy = xs - cx, ys - cy
    rho2 = dx * dx + dy * dy + 1e-12
    res = np.sqrt(rho2) - r
    basis = np.array([(dx * dx - dy * dy) / rho2, 2.0 * dx * dy / rho2])
    (cc, cs), (_, ss) = basis @ basis.T
    bc, bs = basis @ res
    det = cc * ss - cs * cs
    if not abs(det) > 1e-12:
        return math.nan
    return math.hypot((ss * bc - cs * bs) / det, (cc * bs - cs * bc) / det)


def side_straightness_reference(xs, ys, cx, cy, r):
    dx, dy = xs - cx, ys - cy
    res = np.sqrt(dx * dx + dy * dy) - r
    inlier = np.abs(res) < max(1.5, 0.06 * r)
    right = dx >= 0
    sides = np.array([inlier & ~right, inlier & right], np.float64)
    moments = np.array([np.ones_like(dx), dx, dy, dx * dx, dx * dy, dy * dy, res * res])
    n, sx, sy, sxx, sxy, syy, srr = moments @ sides.T
    out = np.zeros((2, 3))
    for k in (0, 1):
        out[k, 0] = n[k]
        if n[k] < 1:
            continue
        mx, my = sx[k] / n[k], sy[k] / n[k]
        var_y, cov = syy[k] / n[k] - my * my, sxy[k] / n[k] - mx * my
        line = sxx[k] / n[k] - mx * mx - (cov * cov / var_y if var_y > 0 else 0.0)
        out[k, 1], out[k, 2] = math.sqrt(max(line, 0.0)), math.sqrt(srr[k] / n[k])
    return out


def row_profile_reference(
    gray: np.ndarray, cx: float, cy: float, radius: float, width_share: float = 0.6
) -> np.ndarray:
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


def spectrum_reference(y: np.ndarray, oversample: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """Power on a frequency grid ``oversample`` times finer than 1/len (zero-padded FFT)."""
    n = y.size
    size = 1 << int(math.ceil(math.log2(oversample * n)))
    power = np.abs(np.fft.rfft(y, size)) ** 2 / n
    return np.arange(power.size) / size, power


def harmonic_peak_reference(y, aliased=False):
    """The harmonic-sum periodogram peak of a detrended profile (cycles per row), or -1
    (``aliased``: harmonics past the Nyquist limit at the bins they fold to)."""
    n = y.size
    freqs, power = spectrum_reference(y)
    (usable,) = ((freqs >= 1.0 / n) & (freqs <= 0.45)).nonzero()
    if usable.size < 3:
        return -1.0
    harmonic = power[usable].copy()
    size = 2 * (power.size - 1)
    for k, weight in ((2, 0.5), (3, 1.0 / 3.0)):
        idx = k * usable
        if aliased:
            idx = idx % size
            idx = np.where(idx >= power.size, size - idx, idx)
        ok = idx < power.size
        harmonic[ok] += weight * power[idx[ok]]
    i = int(usable[int(harmonic.argmax())])
    f = float(freqs[i])
    if 0 < i < power.size - 1:
        a, b, c = power[i - 1], power[i], power[i + 1]
        denom = a - 2 * b + c
        if denom < 0:
            f += min(1.0, max(-1.0, float(0.5 * (a - c) / denom))) * float(freqs[1])
    return f


def explained_reference(y: np.ndarray, freqs: np.ndarray, aliased: bool = False, dropped: int = 0) -> np.ndarray:
    """Variance of ``y`` that a quadratic baseline plus a 3-harmonic series explains,
    for each frequency of ``freqs`` (cycles per row): batched normal equations, one
    solve for all (harmonics at or above the Nyquist limit are left out unless ``aliased``;
    those of the mask ``dropped``, 1 the 2nd and 2 the 3rd, always)."""
    n = y.size
    # Design matrices as rows (freqs × 9 × n): baseline, then cos and sin of the
    # three harmonics, the upper two by the angle-sum identities (cheaper than trig).
    a = np.empty((freqs.size, 9, n))
    a[:, :3] = baseline(n).T
    phase = (2 * np.pi) * freqs[:, None] * np.arange(n, dtype=np.float64)
    c1, s1 = np.cos(phase), np.sin(phase)
    a[:, 3], a[:, 6] = c1, s1
    a[:, 4], a[:, 7] = c1 * c1 - s1 * s1, 2.0 * c1 * s1
    a[:, 5], a[:, 8] = a[:, 4] * c1 - a[:, 7] * s1, a[:, 7] * c1 + a[:, 4] * s1
    for k, (cos_row, sin_row) in ((2, (4, 7)), (3, (5, 8))):
        folded = k * freqs >= 0.5
        if folded.any() and not aliased:
            a[folded, cos_row] = a[folded, sin_row] = 0.0
        if dropped & (k - 1):
            a[:, cos_row] = a[:, sin_row] = 0.0
    aty = a @ y
    coef = np.linalg.solve(a @ a.transpose(0, 2, 1) + 1e-9 * np.eye(9), aty[:, :, None])[:, :, 0]
    return (coef * aty).sum(axis=1)


def colliding_reference(f: float, n: int, aliased: bool) -> int:
    """The harmonics (mask: 1 the 2nd, 2 the 3rd) that ``n`` rows fold to within 1/n of
    a lower harmonic's folded frequency (only when folded harmonics are fitted)."""

    def folded(x: float) -> float:
        return abs(x - np.floor(x + 0.5))

    if not aliased:
        return 0
    return sum(k - 1 for k in (2, 3) if any(abs(folded(k * f) - folded(j * f)) < 1.0 / n for j in range(1, k)))


def refine_reference(
    y: np.ndarray, f: float, span: float = 0.04, steps: int = 5, aliased: bool = False
) -> tuple[float, float, float]:
    """The frequency near ``f`` whose 3-harmonic series explains most of ``y``, the
    variance it explains (over a quadratic baseline), and the most that half of it
    explains (searched the same way, for the subharmonic check).

    The periodogram peak is biased when only two or three periods are in view;
    a least-squares fit is not. Every frequency of both grids is fitted at once,
    and a parabola through the best of them and its neighbours places the maximum
    between grid points.
    """
    grid = f * (1.0 + np.linspace(-span, span, steps))
    n = y.size
    explained = explained_reference(y, grid, aliased, colliding_reference(f, n, aliased))
    half = float(explained_reference(y, 0.5 * grid, aliased, colliding_reference(0.5 * f, n, aliased)).max())
    best = int(explained.argmax())
    if 0 < best < steps - 1:
        lo, mid, hi = explained[best - 1 : best + 2]
        curve = lo - 2 * mid + hi
        if curve < 0:
            shift = 0.5 * (lo - hi) / curve
            return float(grid[best] + shift * (grid[1] - grid[0])), float(mid - 0.25 * (lo - hi) * shift), half
    return float(grid[best]), float(explained[best]), half


def green_block_means_reference(image: np.ndarray) -> np.ndarray:
    """A colour frame's green samples ``image[::2, ::2, 1]`` halved by OpenCV."""
    samples = np.ascontiguousarray(image[::2, ::2, 1])
    h, w = samples.shape
    return cv2.resize(samples, (w // 2, h // 2), interpolation=cv2.INTER_AREA)


def ceiling_and_excess_reference(small: np.ndarray, times: int) -> tuple[np.ndarray, np.ndarray, float, float]:
    """The coarse pass's ceiling as OpenCV calls gave it: ``times`` INTER_AREA halvings
    into blocks, a 3×3 erosion with replicated borders; the excess over the blocks
    spread back by INTER_NEAREST."""
    h, w = small.shape
    size = 1 << times
    hb, wb = max(1, h // size), max(1, w // size)
    blocks = small[: hb * size, : wb * size]
    for _ in range(times):
        blocks = cv2.resize(blocks, (blocks.shape[1] // 2, blocks.shape[0] // 2), interpolation=cv2.INTER_AREA)
    blocks = cv2.erode(blocks, np.ones((3, 3), np.uint8), borderType=cv2.BORDER_REPLICATE)
    excess = cv2.subtract(small, cv2.resize(blocks, (w, h), interpolation=cv2.INTER_NEAREST))
    return blocks, excess, float(excess.max()), float(blocks.mean())


def closed_mask_reference(excess: np.ndarray, delta: float, rows: int) -> np.ndarray:
    """Threshold and vertical closing by OpenCV."""
    _, mask = cv2.threshold(excess, delta, 1, cv2.THRESH_BINARY)
    return cv2.morphologyEx(mask, cv2.MORPH_CLOSE, np.ones((rows, 1), np.uint8))


def bloom_model_reference(
    p: np.ndarray, n: int, exposure: float, full: float, centre: float, radius: float, sensor=WHOLE_SENSOR
):
    """:func:`detection.fingerprint_kernels.bloom_model` by whole-array convolutions."""
    period, phase, on, level, floor, share, bloom_sigma, falloff, blur = p

    def taps(sigma: float, halo: int) -> np.ndarray:
        k = np.arange(-min(halo, math.ceil(3.2 * sigma)), min(halo, math.ceil(3.2 * sigma)) + 1)
        w = np.exp(-0.5 * (k / sigma) ** 2)
        return w / w.sum()

    def on_time(x: np.ndarray) -> np.ndarray:
        k = np.floor((x - phase) / period)
        return k * on + np.clip(x - phase - k * period, 0.0, on)

    psf, bloom = taps(blur, 8), taps(bloom_sigma, 16)
    hp, hb = psf.size // 2, bloom.size // 2
    y = np.arange(-hp - hb, n + hp + hb, dtype=float)
    u = (y - centre) / radius
    lit = floor + level * (1.0 - falloff * u * u) * (on_time(y + exposure) - on_time(y)) / exposure
    source = np.where(np.abs(y - centre) <= radius, lit, floor)
    blurred = np.convolve(source, psf, "valid")  # rows -hb … n + hb
    rows = np.arange(-hb, n + hb)
    on_sensor = (rows >= sensor[0]) & (rows < sensor[1])
    spill = np.convolve(np.where(on_sensor, np.maximum(blurred - full, 0.0), 0.0), bloom, "valid")
    return np.minimum(full, blurred[hb : hb + n] + share * spill)


def halo_profile_reference(
    gray: np.ndarray, cx: float, cy: float, radius: float, near: float, far: float, reach: float, cap: float
) -> np.ndarray | None:
    """Each row's mean of the pixels ``near`` to ``far`` px beyond the circle's edge
    along the row (either side) and below ``cap``, for the rows within ``reach`` of the
    radius from the centre; None when a row has no such pixel."""
    h, w = gray.shape
    r0 = max(0, int(math.ceil(cy - reach * radius)))
    r1 = min(h, int(math.floor(cy + reach * radius)) + 1)
    if r1 <= r0:
        return None
    rows = np.arange(r0, r1)[:, None]
    beyond = np.abs(np.arange(w)[None, :] - cx) - np.sqrt(np.maximum(radius * radius - (rows - cy) ** 2, 0.0))
    region = gray[r0:r1].astype(float)
    keep = (beyond >= near) & (beyond <= far) & (region < cap)
    if not keep.any(axis=1).all():
        return None
    return (region * keep).sum(axis=1) / keep.sum(axis=1)
