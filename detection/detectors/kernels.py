"""Compiled (numba, nopython) kernels of the blob detector's per-candidate work.

Why compiled: on the target machines a NumPy call costs one to a few microseconds
whatever its size, and the blob detector's work after its one full-frame pass is
on small arrays (a few hundred rim points, a few dozen rows per candidate), so
the number of calls, not of pixels, set its time. Each kernel here does one
stage as a single call over flat arrays: the candidate windows' smoothing,
masking and local background, the rim crossings of all rows of all candidates,
the batched circle fits (Kåsa + one robust Gauss–Newton step with Tukey
weights), the rim blur and extent per candidate, the verdict's shape
measurements, two histogram statistics of 8-bit images (the frame's noise,
an order statistic) that replace a sort or a partition, and the coarse pass's
shrinking, ceiling and mask (:mod:`.coarse`).

The maths and thresholds are those of the NumPy and OpenCV versions they replace (kept as
references in ``detection/tests/numpy_reference.py`` and compared in
``detection/tests/test_kernels.py``); float32 is kept where those computed in
float32 so the rim points agree to the last bit (the 5×5 smoothing, summed in
another order than OpenCV's, agrees to float32 rounding). ``cache=True`` keeps
the compiled code on disk (``__pycache__``), so only the first run compiles;
:func:`warm_up` loads or compiles it before a process times its first frame.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

F32 = np.float32


@njit(cache=True)
def window_background_and_mask(frame, smooth, label_img, labels, k, ox, oy, x0, y0, reach, fallback):
    """The local background of a candidate's window (the value at the lower quarter
    of its border pixels in ``frame``, or ``fallback`` with fewer than 8 of them), and
    ``smooth`` set to it, in place, outside the candidate's own pixels widened by
    ``reach`` frame px along rows (a whole label pixel at a time).

    The window is the frame region [x0, x0 + width) × [y0, y0 + height) of
    ``smooth``'s shape; labels are read on ``label_img`` (``k`` frame px per its
    pixel, its top-left at frame (ox, oy)).
    """
    hh, ww = smooth.shape
    roi = frame[y0 : y0 + hh, x0 : x0 + ww]  # its border only is read
    nb = 2 * ww + 2 * max(hh - 2, 0)  # as the top, bottom, left, right lines list them
    local = fallback
    if nb >= 8:
        # The (nb // 4)-th smallest border level, by counting (the levels are 8-bit).
        counts = np.zeros(256, np.int64)
        for x in range(ww):
            counts[roi[0, x]] += 1
            counts[roi[hh - 1, x]] += 1
        for y in range(1, hh - 1):
            counts[roi[y, 0]] += 1
            counts[roi[y, ww - 1]] += 1
        seen = 0
        for level in range(256):
            seen += counts[level]
            if seen > nb // 4:
                local = float(level)
                break
    lh, lw = label_img.shape
    lx0, lx1 = x0 // k, -(-(x0 + ww) // k)
    kox, koy = ox // k, oy // k
    rr = -(-reach // k) if reach > 0 else 0
    nl = labels.size
    # Own label pixels of the window's label rows, then widened by rr along rows,
    # then spread over the frame pixels they cover (``keep``), so that each frame
    # row is masked by one plain loop (which vectorises; a loop per label pixel did not).
    nx = lx1 - lx0
    hit = np.zeros(nx, np.uint8)
    near = np.zeros(nx, np.uint8)
    keep = np.zeros(ww, np.uint8)
    kept = 0
    fill = F32(local)
    last_ly = -1
    for y in range(hh):
        ly = (y0 + y) // k
        if ly != last_ly:
            last_ly = ly
            iy = ly - koy
            hit[:] = 0
            if nl and 0 <= iy < lh:
                label_row = label_img[iy]
                for j in range(max(0, kox - lx0), min(nx, lw + kox - lx0)):
                    v = label_row[lx0 + j - kox]
                    own = v == labels[0]
                    for q in range(1, nl):
                        own |= v == labels[q]
                    hit[j] = own
            lit = 0  # own pixels in j - rr … j + rr, slid along the row
            for d in range(min(nx, rr)):
                lit += hit[d]
            for j in range(nx):
                if j + rr < nx:
                    lit += hit[j + rr]
                if j - rr - 1 >= 0:
                    lit -= hit[j - rr - 1]
                near[j] = lit > 0
            kept = 0
            if k == 1:
                for x in range(ww):
                    keep[x] = near[x]
                    kept += near[x]
            else:
                for j in range(nx):
                    for x in range(max(0, (lx0 + j) * k - x0), min(ww, (lx0 + j + 1) * k - x0)):
                        keep[x] = near[j]
                        kept += near[j]
        if kept < ww:
            row = smooth[y]
            for x in range(ww):
                row[x] = row[x] if keep[x] else fill
    return local


@njit(cache=True)
def _reflect_101(i, n):
    """Index ``i`` folded into [0, n) as OpenCV's BORDER_REFLECT_101 does (… 2 1 | 0 1 2 … n-1 | n-2 …)."""
    if n == 1:
        return 0
    while i < 0 or i >= n:
        i = -i if i < 0 else 2 * n - 2 - i
    return i


@njit(cache=True)
def gaussian5(frame, x0, y0, taps, out):
    """The window of ``frame`` (8-bit, C-contiguous) at (x0, y0) of ``out``'s shape,
    filtered by the separable 5-tap kernel ``taps`` (float32, symmetric) along rows
    then columns, borders reflected (BORDER_REFLECT_101), into ``out`` (float32): what
    ``cv2.sepFilter2D(roi, cv2.CV_32F, taps, taps)`` gives, to within float32
    rounding (about 1e-7 relative). The window is read in place, its rows as the
    frame's (a view of it would hide their unit stride, which the loops need to
    vectorise)."""
    h, w = out.shape
    k0, k1, k2 = taps[0], taps[1], taps[2]
    # Each row converted once into a buffer padded by its reflected borders, and the
    # row pass written between two reflected rows each side, so both inner loops
    # read plain neighbours (and vectorise): folding indices per row in the column
    # pass cost as much as the arithmetic.
    pad = np.empty(w + 4, np.float32)
    tmp = np.empty((h + 4, w), np.float32)
    for y in range(h):
        row = frame[y0 + y]
        for x in range(w):
            pad[x + 2] = F32(row[x0 + x])
        for x in (-2, -1, w, w + 1):
            pad[x + 2] = F32(row[x0 + _reflect_101(x, w)])
        dst = tmp[y + 2]
        for x in range(w):
            dst[x] = pad[x + 2] * k2 + (pad[x + 1] + pad[x + 3]) * k1 + (pad[x] + pad[x + 4]) * k0
    for y in (-2, -1, h, h + 1):
        tmp[y + 2, :] = tmp[_reflect_101(y, h) + 2]
    for y in range(h):
        ym2, ym1, mid, yp1, yp2 = tmp[y], tmp[y + 1], tmp[y + 2], tmp[y + 3], tmp[y + 4]
        dst = out[y]
        for x in range(w):
            dst[x] = mid[x] * k2 + (ym1[x] + yp1[x]) * k1 + (ym2[x] + yp2[x]) * k0


@njit(cache=True)
def smooth_and_mask_windows(
    gray, box_x0, box_y0, box_w, box_h, label_img, label_values, label_starts, k, ox, oy, reach, fallback, taps
):
    """The levels every candidate's rows are read on, for all candidates at once:
    each window of the frame ``gray`` (8-bit, C-contiguous; read in place)
    smoothed by :func:`gaussian5`, then set to the window's local background outside
    the candidate's own pixels (see :func:`window_background_and_mask`; candidate c's
    labels are ``label_values[label_starts[c]:label_starts[c + 1]]``).

    Returns the smoothed windows end to end (float32) and each window's background.
    """
    count = box_x0.size
    total = 0
    for c in range(count):
        total += box_h[c] * box_w[c]
    v = np.empty(total, np.float32)
    local = np.empty(count)
    pos = 0
    for c in range(count):
        h, w = box_h[c], box_w[c]
        smooth = v[pos : pos + h * w].reshape(h, w)
        gaussian5(gray, box_x0[c], box_y0[c], taps, smooth)
        labels = label_values[label_starts[c] : label_starts[c + 1]]
        local[c] = window_background_and_mask(
            gray, smooth, label_img, labels, k, ox, oy, box_x0[c], box_y0[c], reach, fallback
        )
        pos += h * w
    return v, local


@njit(cache=True)
def rim_points(v, box_x0, box_y0, box_w, box_h, box_local, min_contrast, frame_w, step, cut):
    """Rim crossings of every row of every candidate window, laid end to end in ``v``
    (float32, window after window, row after row).

    Each row kept (contrast over the window's local background at least
    ``min_contrast`` and 30 % of the window's peak contrast) is cut at ``cut`` of its
    height (a half for a blurred step): its first and last pixel at or above it, interpolated to sub-pixel
    towards the neighbour below; ends at the window's edge, at the frame's border or
    against the candidate's mask (a neighbour set to the background, where the coarse
    mask fell short of the light) are dropped. Returns the window peaks, then per point (left before right, in
    row order): x, y, rim blur σ (a blurred step's height over ±``step`` px divided
    by its slope·√2π) and the candidate it belongs to.
    """
    count = box_x0.size
    total_rows = 0
    for c in range(count):
        total_rows += box_h[c]
    peaks = np.zeros(count, np.float32)
    xs = np.empty(2 * total_rows, np.float64)
    ys = np.empty(2 * total_rows, np.float64)
    blur = np.empty(2 * total_rows, np.float32)
    group = np.empty(2 * total_rows, np.intp)
    sqrt_2pi = F32(math.sqrt(2.0 * math.pi))
    half, share = F32(cut), F32(0.3)
    tiny, small = F32(1e-6), F32(1e-3)
    # The levels are never negative, so their float32 bits order as int32 do: the
    # row maxima are taken on the bits, which vectorises (a float max does not).
    bits = v.view(np.int32)
    rowmax = np.empty(total_rows, np.int32)
    n = 0
    pos = 0
    first_row = 0
    for c in range(count):
        wd, ht = box_w[c], box_h[c]
        local = F32(box_local[c])
        for row in range(ht):
            lo = pos + row * wd
            m = bits[lo]
            for i in range(lo, lo + wd):
                m = max(m, bits[i])
            rowmax[first_row + row] = m
        maxima = rowmax[first_row : first_row + ht].view(np.float32)
        peak = maxima.max() if ht else F32(-np.inf)
        peaks[c] = peak
        floor_c = max(F32(min_contrast), share * (peak - local))
        for row in range(ht):
            lo = pos + row * wd
            hi = lo + wd - 1
            rowmax_f = maxima[row]
            contrast = rowmax_f - local
            if not contrast >= floor_c:
                continue
            t = local + half * contrast
            first = lo
            while v[first] < t:
                first += 1
            last = hi
            while v[last] < t:
                last -= 1
            for side in range(2):
                if side == 0:
                    if not (first > lo and box_x0[c] + (first - 1 - lo) > 0):
                        continue
                    below, out = first - 1, -1
                else:
                    if not (last < hi and box_x0[c] + (last + 1 - lo) < frame_w - 1):
                        continue
                    below, out = last + 1, 1
                dark, lit = v[below], v[below - out]
                if dark == local:
                    continue  # the run ends where the candidate's mask does, not at a rim
                rise = max(lit - dark, tiny)
                frac = min(max((t - dark) / rise, F32(0.0)), F32(1.0))
                xs[n] = below - lo + box_x0[c] - out * np.float64(frac)
                ys[n] = box_y0[c] + row
                a, b = below - out * (step + 1), below + out * step
                inner = local if (a < lo or a > hi) else v[a]
                outer = local if (b < lo or b > hi) else v[b]
                blur[n] = (inner - outer) / (max(rise, small) * sqrt_2pi)
                group[n] = c
                n += 1
        pos += wd * ht
        first_row += ht
    # Copies: contiguous arrays, so callers from Python and from other kernels share one compile.
    return peaks, xs[:n].copy(), ys[:n].copy(), blur[:n].copy(), group[:n].copy()


@njit(cache=True)
def measure_windows(
    gray, box_x0, box_y0, box_w, box_h, label_img, label_values, label_starts, k, ox, oy, reach, fallback, taps,
    min_contrast, frame_w, step, cut, iterations,
):  # fmt: skip
    """A blob detector's measurement of its candidates, its four stages in one call
    (a call from Python costs microseconds, and the stripes of one node are merged
    and measured again one pair at a time): :func:`smooth_and_mask_windows`,
    :func:`rim_points`, :func:`fit_circles_grouped` and :func:`rim_blur_and_extent`.

    Returns the rim points (xs, ys, laid end to end by candidate) and a row per
    candidate (one array, read from Python in one go): its window's background and
    peak, whether it has a fit, the fit's row (:func:`fit_circles_grouped`) and the
    rim blur and extent row (:func:`rim_blur_and_extent`)."""
    v, local = smooth_and_mask_windows(
        gray, box_x0, box_y0, box_w, box_h, label_img, label_values, label_starts, k, ox, oy, reach, fallback, taps
    )
    peaks, xs, ys, blur, group = rim_points(v, box_x0, box_y0, box_w, box_h, local, min_contrast, frame_w, step, cut)
    count = box_x0.size
    rows, has = fit_circles_grouped(xs, ys, group, count, iterations)
    rim = rim_blur_and_extent(xs, ys, blur, group, count, rows, has)
    summary = np.empty((count, 3 + rows.shape[1] + rim.shape[1]))
    for c in range(count):
        summary[c, 0], summary[c, 1], summary[c, 2] = local[c], peaks[c], has[c]
        summary[c, 3 : 3 + rows.shape[1]] = rows[c]
        summary[c, 3 + rows.shape[1] :] = rim[c]
    return xs, ys, summary


@njit(cache=True)
def _kth_in_place(values, k):
    """The k-th smallest (from 0) of ``values`` by quickselect, reordering them: the
    element ``np.sort(values)[k]`` (compiles far faster than a sort)."""
    lo, hi = 0, values.size - 1
    while lo < hi:
        pivot = values[(lo + hi) // 2]
        i, j = lo, hi
        while i <= j:
            while values[i] < pivot:
                i += 1
            while values[j] > pivot:
                j -= 1
            if i <= j:
                values[i], values[j] = values[j], values[i]
                i += 1
                j -= 1
        if k <= j:
            hi = j
        elif k >= i:
            lo = i
        else:
            break
    return values[k]


@njit(cache=True)
def _tukey_median(values, lo, hi):
    """The upper median (element n // 2 of the sorted values) of values[lo:hi]."""
    return _kth_in_place(values[lo:hi].copy(), (hi - lo) // 2)


@njit(cache=True)
def fit_circles_grouped(xs, ys, group, count, iterations):
    """Robust circles through ``count`` groups of points sorted by group (see
    :func:`detection.detectors.circles.fit_circles`): Kåsa about each group's
    centroid, then up to ``iterations`` IRLS Gauss–Newton steps on the geometric
    distance with Tukey weights, taken for all groups unless every outline is
    clean (under 3 % of points off by more than max(1 px, 3 % of r)).

    Returns (count × 6) rows cx, cy, r, rms, inlier share, points; and whether
    each group has a fit.
    """
    out = np.zeros((count, 6))
    has = np.zeros(count, np.bool_)
    npts = xs.size
    if npts == 0:
        return out, has
    starts = np.zeros(count + 1, np.intp)
    for i in range(npts):
        starts[group[i] + 1] += 1
    for k in range(count):
        starts[k + 1] += starts[k]
    mx = np.zeros(count)
    my = np.zeros(count)
    ok = np.zeros(count, np.bool_)
    ax = np.zeros(count)
    ay = np.zeros(count)
    r = np.ones(count)
    px = np.empty(npts)
    py = np.empty(npts)
    for k in range(count):
        lo, hi = starts[k], starts[k + 1]
        size = hi - lo
        sx = 0.0
        sy = 0.0
        for i in range(lo, hi):
            sx += xs[i]
            sy += ys[i]
        safe = max(size, 1)
        mx[k], my[k] = sx / safe, sy / safe
        sxx = sxy = syy = sxz = syz = sz = 0.0
        for i in range(lo, hi):
            x = xs[i] - mx[k]
            y = ys[i] - my[k]
            px[i], py[i] = x, y
            z = x * x + y * y
            sxx += x * x
            sxy += x * y
            syy += y * y
            sxz += x * z
            syz += y * z
            sz += z
        det = sxx * syy - sxy * sxy
        good = size >= 5 and abs(det) >= 1e-12
        inv = 0.5 / (det if good else 1.0)
        ax[k] = (syy * sxz - sxy * syz) * inv
        ay[k] = (sxx * syz - sxy * sxz) * inv
        r2 = sz / safe + (ax[k] * ax[k] + ay[k] * ay[k])
        good = good and np.isfinite(r2) and r2 > 0
        ok[k] = good
        r[k] = math.sqrt(r2) if good else 1.0
    res = np.empty(npts)
    absres = np.empty(npts)
    dist = np.empty(npts)
    for it in range(iterations):
        for k in range(count):
            for i in range(starts[k], starts[k + 1]):
                ox, oy = px[i] - ax[k], py[i] - ay[k]
                d = math.sqrt(ox * ox + oy * oy) + 1e-9
                dist[i] = d
                res[i] = d - r[k]
                absres[i] = abs(res[i])
        if it == 0:
            clean = True
            for k in range(count):
                if not ok[k]:
                    continue
                tol = max(1.0, 0.03 * r[k])
                off = 0
                for i in range(starts[k], starts[k + 1]):
                    if absres[i] > tol:
                        off += 1
                if off > 0.03 * (starts[k + 1] - starts[k]):
                    clean = False
            if clean:
                break
        largest = 0.0
        for k in range(count):
            lo, hi = starts[k], starts[k + 1]
            if hi == lo:
                continue
            c = 4.685 * max(0.5, 1.4826 * _tukey_median(absres, lo, hi))
            a00 = a01 = a11 = a02 = a12 = a22 = b0 = b1 = b2 = 0.0
            for i in range(lo, hi):
                if not absres[i] < c:
                    continue
                u = res[i] / c
                wt = (1.0 - u * u) ** 2
                jx = (px[i] - ax[k]) / -dist[i]
                jy = (py[i] - ay[k]) / -dist[i]
                a00 += wt * jx * jx
                a01 += wt * jx * jy
                a11 += wt * jy * jy
                a02 += wt * jx
                a12 += wt * jy
                a22 += wt
                b0 += wt * jx * res[i]
                b1 += wt * jy * res[i]
                b2 += wt * res[i]
            # [[a00, a01, -a02], [a01, a11, -a12], [-a02, -a12, a22]] @ step = (-b0, -b1, b2)
            a, b, cc, d, e, f = a00, a01, -a02, a11, -a12, a22
            v0, v1, v2 = -b0, -b1, b2
            adj00, adj01, adj02 = d * f - e * e, cc * e - b * f, b * e - cc * d
            adj11, adj12, adj22 = a * f - cc * cc, b * cc - a * e, a * d - b * b
            det = a * adj00 + b * adj01 + cc * adj02
            if not (ok[k] and abs(det) >= 1e-12):
                continue
            inv = 1.0 / det
            sx = (adj00 * v0 + adj01 * v1 + adj02 * v2) * inv
            sy = (adj01 * v0 + adj11 * v1 + adj12 * v2) * inv
            sr = (adj02 * v0 + adj12 * v1 + adj22 * v2) * inv
            ax[k] += sx
            ay[k] += sy
            r[k] += sr
            if not (np.isfinite(r[k]) and r[k] > 0):
                ok[k] = False
                r[k] = 1.0
            largest = max(largest, abs(sx), abs(sy), abs(sr))
        if largest < 1e-3:
            break
    for k in range(count):
        lo, hi = starts[k], starts[k + 1]
        if not ok[k]:
            continue
        tol = max(1.5, 0.06 * r[k])
        n_in = 0
        sq = 0.0
        for i in range(lo, hi):
            ox, oy = px[i] - ax[k], py[i] - ay[k]
            e = math.sqrt(ox * ox + oy * oy) - r[k]
            if abs(e) < tol:
                n_in += 1
                sq += e * e
        if n_in == 0:
            continue
        has[k] = True
        out[k, 0] = ax[k] + mx[k]
        out[k, 1] = ay[k] + my[k]
        out[k, 2] = r[k]
        out[k, 3] = math.sqrt(sq / n_in)
        out[k, 4] = n_in / (hi - lo)
        out[k, 5] = hi - lo
    return out, has


@njit(cache=True)
def rim_blur_and_extent(xs, ys, blur, group, count, fits, has):
    """Per candidate (points sorted by candidate): the upper median rim blur of its
    points where the rim crosses the row at under 45° from square (|x − cx| ≥ 0.7 r
    on its fit, which stretches the blur under √2; all its points if none does, or
    without a fit), and its points' extent. Rows: σ, x_min, y_min, x_max, y_max, n.

    ``fits`` and ``has`` are :func:`fit_circles_grouped`'s output."""
    out = np.zeros((count, 6))
    out[:, 0] = np.inf
    starts = np.zeros(count + 1, np.intp)
    for i in range(xs.size):
        starts[group[i] + 1] += 1
    for k in range(count):
        starts[k + 1] += starts[k]
    for k in range(count):
        lo, hi = starts[k], starts[k + 1]
        if hi == lo:
            continue
        cx, r = (fits[k, 0], fits[k, 2]) if has[k] else (0.0, 0.0)
        chosen = np.empty(hi - lo, np.float32)
        n = 0
        for i in range(lo, hi):
            if not (r > 0 and abs(xs[i] - cx) < 0.7 * r):
                chosen[n] = blur[i]
                n += 1
        if n == 0:
            chosen[:] = blur[lo:hi]
            n = hi - lo
        out[k, 0] = _kth_in_place(chosen[:n], n // 2)
        x_min = x_max = xs[lo]
        y_min = y_max = ys[lo]
        for i in range(lo, hi):
            x_min, x_max = min(x_min, xs[i]), max(x_max, xs[i])
            y_min, y_max = min(y_min, ys[i]), max(y_max, ys[i])
        out[k, 1], out[k, 2], out[k, 3], out[k, 4] = x_min, y_min, x_max, y_max
        out[k, 5] = hi - lo
    return out


@njit(cache=True)
def own_mask(label_img, labels, k, ox, oy, x0, y0, x1, y1):
    """A candidate's own pixels in the frame window [x0, x1) × [y0, y1), as 0/1 (its
    ``labels`` on ``label_img``, ``k`` frame px per label pixel, top-left at (ox, oy))."""
    lh, lw = label_img.shape
    kox, koy = ox // k, oy // k
    out = np.zeros((y1 - y0, x1 - x0), np.uint8)
    # One frame row per label row, copied to the k frame rows it covers.
    row = np.zeros(x1 - x0, np.uint8)
    for ly in range(y0 // k, -(-y1 // k)):
        iy = ly - koy
        if iy < 0 or iy >= lh:
            continue
        any_own = False
        for lx in range(x0 // k, -(-x1 // k)):
            ix = lx - kox
            own = 0
            if 0 <= ix < lw:
                v = label_img[iy, ix]
                for q in range(labels.size):
                    if v == labels[q]:
                        own = 1
                        any_own = True
                        break
            for x in range(max(lx * k, x0) - x0, min((lx + 1) * k, x1) - x0):
                row[x] = own
        if any_own:
            for y in range(max(ly * k, y0) - y0, min((ly + 1) * k, y1) - y0):
                out[y, :] = row
    return out


@njit(cache=True)
def share_beyond(label_img, labels, k, ox, oy, x0, y0, x1, y1, cx, cy, reach):
    """Share of a candidate's own pixels in the frame window [x0, x1) × [y0, y1)
    (label pixels scaled up by ``k``) farther than ``reach`` from (cx, cy); 1 without any."""
    lh, lw = label_img.shape
    kox, koy = ox // k, oy // k
    nl = labels.size
    inside = 0
    far = 0
    for y in range(y0, y1):
        iy = y // k - koy
        if iy < 0 or iy >= lh:
            continue
        for x in range(x0, x1):
            ix = x // k - kox
            if ix < 0 or ix >= lw:
                continue
            v = label_img[iy, ix]
            own = False
            for q in range(nl):
                if v == labels[q]:
                    own = True
                    break
            if own:
                inside += 1
                if math.hypot(x - cx, y - cy) > reach:
                    far += 1
    if inside == 0:
        return 1.0
    return far / inside


@njit(cache=True)
def ellipse_amplitude(xs, ys, cx, cy, r):
    """Amplitude of the ``A·cos 2θ + B·sin 2θ`` part of the points' residuals about
    the circle (half the difference of an ellipse's axes), by least squares; NaN
    when the 2×2 normal equations are singular."""
    cc = cs = ss = bc = bs = 0.0
    for i in range(xs.size):
        dx, dy = xs[i] - cx, ys[i] - cy
        rho2 = dx * dx + dy * dy + 1e-12
        res = math.sqrt(rho2) - r
        c2 = (dx * dx - dy * dy) / rho2
        s2 = 2.0 * dx * dy / rho2
        cc += c2 * c2
        cs += c2 * s2
        ss += s2 * s2
        bc += c2 * res
        bs += s2 * res
    det = cc * ss - cs * cs
    if not abs(det) > 1e-12:
        return np.nan
    return math.hypot((ss * bc - cs * bs) / det, (cc * bs - cs * bc) / det)


@njit(cache=True)
def side_straightness(xs, ys, cx, cy, r):
    """Per side of the circle (left, right): the inliers' count, the RMS distance
    of their best line x = slope·y + intercept, and their RMS residual on the circle."""
    tol = max(1.5, 0.06 * r)
    m = np.zeros((2, 7))
    for i in range(xs.size):
        dx, dy = xs[i] - cx, ys[i] - cy
        res = math.sqrt(dx * dx + dy * dy) - r
        if not abs(res) < tol:
            continue
        s = 1 if dx >= 0 else 0
        m[s, 0] += 1.0
        m[s, 1] += dx
        m[s, 2] += dy
        m[s, 3] += dx * dx
        m[s, 4] += dx * dy
        m[s, 5] += dy * dy
        m[s, 6] += res * res
    out = np.zeros((2, 3))
    for s in range(2):
        n = m[s, 0]
        out[s, 0] = n
        if n < 1:
            continue
        mx, my = m[s, 1] / n, m[s, 2] / n
        var_y, cov = m[s, 5] / n - my * my, m[s, 4] / n - mx * my
        line = m[s, 3] / n - mx * mx - (cov * cov / var_y if var_y > 0 else 0.0)
        out[s, 1] = math.sqrt(max(line, 0.0))
        out[s, 2] = math.sqrt(m[s, 6] / n)
    return out


@njit(cache=True)
def _sides_straight(xs, ys, cx, cy, r):
    """Each side's (left, right; those with 6 inliers or more, at least one) rim points
    lie on a line clearly closer than on the circle (:func:`side_straightness`)."""
    sides = side_straightness(xs, ys, cx, cy, r)
    judged = 0
    for s in range(2):
        if sides[s, 0] >= 6:
            judged += 1
            if not sides[s, 1] < 0.8 * sides[s, 2]:
                return False
    return judged > 0


@njit(cache=True)
def straight_sides(xs, ys, cx, cy, r, y_min, y_max, trim, trim_share, solid_rows):
    """Whether a candidate's rim points have straight sides (a tube's end, a panel's
    side), as :meth:`~.blob.BlobDetector._straight` describes: all of them, or, with
    ``trim``, those of its middle rows (``trim_share`` of its span left out at each
    end) when it is a solid band (rim points on ``solid_rows`` of its rows) tall
    enough for its circle to bend those rows by a pixel."""
    if _sides_straight(xs, ys, cx, cy, r):
        return True
    span = y_max - y_min
    if not trim or (0.5 - trim_share) ** 2 * span * span / (2.0 * r) < 1.0:
        return False
    rows = np.sort(ys)
    distinct = 1 if rows.size else 0
    for i in range(1, rows.size):
        distinct += rows[i] != rows[i - 1]
    if distinct < solid_rows * (span + 1):
        return False
    lo, hi = y_min + trim_share * span, y_max - trim_share * span
    keep = (ys >= lo) & (ys <= hi)
    return _sides_straight(xs[keep], ys[keep], cx, cy, r)


# The reasons a candidate is not a node (``judge``'s codes; 0: it is one).
REJECTIONS = (
    None, "no fit", "not a circle", "mostly outside the frame", "soft rim", "rim too sharp",
    "inside something bright", "too few points", "one-sided", "spills out", "too little of the disk",
    "straight ends", "tilted bar", "elongated",
)  # fmt: skip
# judge's ``cand`` (a candidate's fit and measurements) and ``params`` (the detector's thresholds).
(J_CX, J_CY, J_R, J_RMS, J_INLIERS, J_X0, J_Y0, J_X1, J_Y1, J_XMIN, J_XMAX, J_YMIN, J_YMAX,
 J_SIGMA, J_PEAK, J_LOCAL, J_AREA) = range(17)  # fmt: skip
(P_MIN_INLIERS, P_MAX_ABS_RMS, P_MAX_REL_RMS, P_MIN_INLIERS_AT_EDGE, P_MIN_SLIVER, P_MAX_SIGMA,
 P_MAX_SIGMA_REL, P_MIN_SIGMA, P_MIN_POINTS, P_MIN_FILL, P_MIN_FILL_STRIPED, P_MIN_IN_FRAME,
 P_HALF_DISK_BLUR, P_TRIM, P_SOLID_ROWS) = range(15)  # fmt: skip


@njit(cache=True)
def judge(cand, xs, ys, label_img, labels, k, ox, oy, ceiling, small_h, small_w, scale, w, h, rmin, rmax, params,
          partial, allow_straight):  # fmt: skip
    """Why a fitted candidate is not a node (a code of REJECTIONS, 0 when it is one),
    as :meth:`~.blob.BlobDetector._reject` reasons, in one call; and whether its
    tilted-bar test, which needs OpenCV's rectangle, is still to be made: then the
    code is that of the last test (elongated or not), which comes after it.

    ``cand`` holds the fit and measurements (the J_* indices), ``params`` the
    thresholds (P_*); the rim points ``xs``, ``ys``; the candidate's labels on
    ``label_img`` (``k`` frame px a label pixel, its top-left at frame (ox, oy));
    the coarse ceiling's blocks over a shrunk frame of ``small_h`` × ``small_w``
    (``scale`` frame px each); the frame's size and the node radii looked for."""
    cx, cy, r, rms, inliers = cand[J_CX], cand[J_CY], cand[J_R], cand[J_RMS], cand[J_INLIERS]
    x0, y0, x1, y1 = int(cand[J_X0]), int(cand[J_Y0]), int(cand[J_X1]), int(cand[J_Y1])
    x_min, x_max, y_min, y_max = cand[J_XMIN], cand[J_XMAX], cand[J_YMIN], cand[J_YMAX]
    sigma, peak, local, area = cand[J_SIGMA], cand[J_PEAK], cand[J_LOCAL], cand[J_AREA]
    # A circle of a radius looked for; cut by the frame, held to it more strictly.
    if not (rmin <= r <= rmax) or not (
        inliers >= params[P_MIN_INLIERS] and rms <= max(params[P_MAX_ABS_RMS], params[P_MAX_REL_RMS] * r)
    ):
        return 2, False
    cut = (x0 <= 0, y0 <= 0, x1 >= w, y1 >= h)  # left, top, right, bottom
    any_cut = cut[0] or cut[1] or cut[2] or cut[3]
    if inliers < params[P_MIN_INLIERS_AT_EDGE] and any_cut:
        return 2, False
    # More than a sliver along a border that cuts it; cut to half its disk or less,
    # on its circle by a share of its radius (no absolute floor).
    reach = (x_max + 1.0, y_max + 1.0, w - x_min, h - y_min)
    for i in range(4):
        if cut[i] and reach[i] < params[P_MIN_SLIVER]:
            return 3, False
    half = r + params[P_HALF_DISK_BLUR]
    if rms > params[P_MAX_REL_RMS] * r:
        for i in range(4):
            if cut[i] and reach[i] <= half:
                return 2, False
    # A rim neither soft (a reflection, a glow) nor sharper than the optics allow.
    if sigma > max(params[P_MAX_SIGMA], params[P_MAX_SIGMA_REL] * r):
        return 4, False
    if sigma < params[P_MIN_SIGMA]:
        return 5, False
    # Standing out of what surrounds it, not only of the ceiling (glare in a panel).
    if peak - local < 0.5 * (peak - ceiling_level(ceiling, small_h, small_w, scale, cx, cy)):
        return 6, False
    if not partial and xs.size < max(params[P_MIN_POINTS], 0.5 * r):
        return 7, False
    # Rim points on both sides, unless the frame cuts that side off.
    if not (x_min < cx - 0.3 * r or cx - r < 2.0):
        return 8, False
    if not (x_max > cx + 0.3 * r or cx + r > w - 3.0):
        return 8, False
    # In (or in the halo just around) its circle, filling a fair share of it, enough
    # of it in the frame.
    around = 1.5 * r + 2.0
    if (x0 < cx - around or x1 > cx + around or y0 < cy - around or y1 > cy + around) and (
        share_beyond(label_img, labels, k, ox, oy, x0, y0, x1, y1, cx, cy, around) > 0.15
    ):
        return 9, False
    inside = r <= cx <= w - r and r <= cy <= h - r
    disk = math.pi * r * r if inside else disk_area_rows(cx, cy, r, w, h)
    spans_disk = y_max - y_min >= 1.5 * r and xs.size >= r
    if not partial and area < (params[P_MIN_FILL_STRIPED] if spans_disk else params[P_MIN_FILL]) * disk:
        return 10, False
    if not partial and not inside and disk < params[P_MIN_IN_FRAME] * math.pi * r * r:
        return 3, False
    # A band: round ends, not a tube's straight ones; whether it is a bar turned from
    # the rows is the caller's test (OpenCV's rectangle), for a whole candidate only.
    band = y_max - y_min < 1.6 * r
    if not allow_straight and band:
        if straight_sides(xs, ys, cx, cy, r, y_min, y_max, not partial, params[P_TRIM], params[P_SOLID_ROWS]):
            return 11, False
    bar = not partial and not any_cut and band
    # A whole outline that is no ellipse (a reflection seen obliquely).
    if xs.size >= 3.0 * r:
        amp = ellipse_amplitude(xs, ys, cx, cy, r)
        if not math.isnan(amp) and (amp >= r or (r + amp) / (r - amp) > 1.2 + 1.5 / r):
            return 13, bar
    return 0, bar


@njit(cache=True)
def node_size(props, idx, w, h, single, whole_points):
    """The radius the whole nodes among ``props[idx]`` agree on (rows: cx, cy, r,
    score, rim points), as :meth:`~.blob.BlobDetector._node_size` describes; NaN for none."""
    inside = np.empty(idx.size)
    m = 0
    first = -1
    for i in idx:
        cx, cy, r, points = props[i, 0], props[i, 1], props[i, 2], props[i, 4]
        if points >= whole_points * r and r <= cx <= w - r and r <= cy <= h - r:
            inside[m] = r
            m += 1
            if first < 0:
                first = i
    if m < 2:
        if single and m == 1 and props[first, 4] >= 3.0 * props[first, 2]:
            return props[first, 2]
        return np.nan
    whole = np.sort(inside[:m])
    ref = whole[m // 2]
    near = 0
    for i in range(m):
        near += abs(whole[i] - ref) <= 0.1 * ref
    return ref if near >= 2 else np.nan


@njit(cache=True)
def suppress(props, w, h, same_size, size_tolerance, overlap, whole_points):
    """Which detections (rows of ``props``: cx, cy, r, score, rim points) are kept, in
    order, as :meth:`~.blob.BlobDetector._suppress` describes: best score first, one
    per centre, none inside a larger circle, no two overlapping by more than
    ``overlap`` of their radii's sum, and with ``same_size`` only those of the
    whole nodes' common radius (within ``size_tolerance`` of it)."""
    n = props.shape[0]
    order = np.argsort(-props[:, 3], kind="mergesort")  # stable, as Python's sort
    cx, cy, r = props[:, 0], props[:, 1], props[:, 2]
    kept = np.empty(n, np.intp)
    m = 0
    for i in order:
        alone = True
        for j in kept[:m]:
            if not math.hypot(cx[i] - cx[j], cy[i] - cy[j]) > 0.7 * max(r[i], r[j]):
                alone = False
                break
        if alone:
            kept[m] = i
            m += 1
    whole = np.empty(m, np.intp)  # none lying inside a larger circle: a stripe of that node fitted alone
    q = 0
    for i in kept[:m]:
        within = False
        for j in kept[:m]:
            if j != i and r[j] > r[i] and math.hypot(cx[i] - cx[j], cy[i] - cy[j]) + r[i] <= 1.2 * r[j]:
                within = True
                break
        if not within:
            whole[q] = i
            q += 1
    apart = np.empty(q, np.intp)
    m = 0
    for i in whole[:q]:
        clear = True
        for j in apart[:m]:
            if not math.hypot(cx[i] - cx[j], cy[i] - cy[j]) > overlap * (r[i] + r[j]):
                clear = False
                break
        if clear:
            apart[m] = i
            m += 1
    apart = apart[:m].copy()
    if not same_size:
        return apart
    ref = node_size(props, apart, w, h, False, whole_points)
    if math.isnan(ref):
        return apart
    out = np.empty(m, np.intp)
    q = 0
    for i in apart:
        if abs(r[i] - ref) <= size_tolerance * ref:
            out[q] = i
            q += 1
    return out[:q].copy()


@njit(cache=True)
def _side_distance(x, y, cx, cy, cos_t, sin_t, half_w, half_h):
    """Distance of (x, y) to the nearer side line of a rectangle centred on (cx, cy),
    its sides turned by the angle of ``cos_t``, ``sin_t``."""
    dx, dy = x - cx, y - cy
    u, v = abs(dx * cos_t + dy * sin_t), abs(dy * cos_t - dx * sin_t)
    return min(abs(u - half_w), abs(v - half_h))


@njit(cache=True)
def share_on_rectangle(xs, ys, cx, cy, width, height, angle_deg, tol):
    """Share of the points within ``tol`` of the sides of a rectangle (centre, sides
    and rotation as ``cv2.minAreaRect`` gives them)."""
    if xs.size == 0:
        return 0.0
    t = math.radians(angle_deg)
    c, s = math.cos(t), math.sin(t)
    near = 0
    for i in range(xs.size):
        if _side_distance(xs[i], ys[i], cx, cy, c, s, 0.5 * width, 0.5 * height) <= tol:
            near += 1
    return near / xs.size


@njit(cache=True)
def rectangle_and_circle_rms(xs, ys, cx, cy, width, height, angle_deg, ccx, ccy, r):
    """RMS distance of the points to the nearest side of a rectangle (centre, sides
    and rotation as ``cv2.minAreaRect`` gives them), and to the circle (ccx, ccy, r)."""
    if xs.size == 0:
        return 0.0, 0.0
    t = math.radians(angle_deg)
    c, s = math.cos(t), math.sin(t)
    rect = circle = 0.0
    for i in range(xs.size):
        d = _side_distance(xs[i], ys[i], cx, cy, c, s, 0.5 * width, 0.5 * height)
        rect += d * d
        e = math.hypot(xs[i] - ccx, ys[i] - ccy) - r
        circle += e * e
    return math.sqrt(rect / xs.size), math.sqrt(circle / xs.size)


@njit(cache=True)
def disk_area_rows(cx, cy, r, w, h):
    """Area of the disk inside the frame [0, w) × [0, h), summed row by row."""
    total = 0.0
    for y in range(max(0, int(cy - r)), min(h, int(cy + r) + 1)):
        yc = y + 0.5
        half = math.sqrt(max(r * r - (yc - cy) ** 2, 0.0))
        total += max(min(cx + half, w) - max(cx - half, 0.0), 0.0)
    return total


@njit("int64(uint8[:, :], int64)", cache=True)  # one compile for every layout
def kth_smallest_u8(values, k):
    """The ``k``-th smallest (from 0) of a 2-D 8-bit array of any layout, by counting:
    what ``np.partition(values.ravel(), k)[k]`` gives, without the copy."""
    counts = np.zeros(256, np.int64)
    h, w = values.shape
    for y in range(h):
        for x in range(w):
            counts[values[y, x]] += 1
    seen = 0
    for level in range(256):
        seen += counts[level]
        if seen > k:
            return level
    return 255


@njit(cache=True)
def neighbour_difference_median(gray, row_step):
    """The median absolute difference of horizontal neighbours on every
    ``row_step``-th row of an 8-bit image (the first level whose cumulative count
    reaches half the differences)."""
    counts = np.zeros(256, np.int64)
    h, w = gray.shape
    for y in range(0, h, row_step):
        for x in range(w - 1):
            a, b = np.int64(gray[y, x + 1]), np.int64(gray[y, x])
            counts[abs(a - b)] += 1
    total = 0
    for level in range(256):
        total += counts[level]
    seen = 0
    for level in range(256):
        seen += counts[level]
        if seen >= total / 2.0:
            return level
    return 256


def warm_up() -> None:
    """Compile (or load from the on-disk cache) every kernel the detector calls from
    Python, with the argument types it calls them with, on tiny inputs: so the first
    frame a process times does not pay for it. (The kernels only other kernels call
    are compiled into those, and need no entry of their own.)"""
    ints = np.array([1, 1, 8, 8], np.intp)
    x0, y0, w, h = (ints[i : i + 1].copy() for i in range(4))
    labels_img = np.ones((4, 4), np.int32)
    labels = np.ones(1, np.int32)
    taps = np.array([0.1, 0.2, 0.4, 0.2, 0.1], np.float32)
    measure_windows(  # the four measuring stages, compiled into it
        np.zeros((16, 16), np.uint8), x0, y0, w, h, labels_img, labels, np.array([0, 1], np.intp), 4, 0, 0, 4, 0.0,
        taps, 18.0, 32, 4, 0.5, 1,
    )  # fmt: skip
    own_mask(labels_img, labels, 4, 0, 0, 0, 0, 8, 8)
    points = np.zeros(3)
    fit_circles_grouped(points, points, np.zeros(3, np.intp), 1, 1)  # also called alone (circles.fit_circles)
    share_on_rectangle(points, points, 0.0, 0.0, 1.0, 1.0, 0.0, 1.0)
    rectangle_and_circle_rms(points, points, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    tilted_panels(np.zeros((2, 2), np.int32), np.zeros((1, 5), np.int32), np.zeros(1, np.intp), 1.5, 0.2, 1.0, 0.0, 0.8)
    props = np.ones((2, 5))
    suppress(props, 8, 8, True, 0.35, 0.75, 2.0)
    node_size(props, np.arange(2), 8, 8, True, 2.0)
    straight_sides(points, points, 0.0, 0.0, 1.0, 0.0, 1.0, True, 0.2, 0.9)
    small_blocks = np.zeros((2, 2), np.uint8)
    judge(np.zeros(17), points, points, labels_img, labels, 4, 0, 0, small_blocks, 2, 2, 4, 8, 8, 4.0, 10.0,
          np.zeros(15), False, False)  # fmt: skip
    disk_area_rows(4.0, 4.0, 2.0, 8, 8)  # circles.disk_area_in_frame
    kth_smallest_u8(np.zeros((2, 2), np.uint8), 0)
    split_parts(np.zeros((2, 2), np.uint8), np.ones((2, 2), np.uint8), 10.0, np.array([0.4, 0.65]), 0, 5, 1, 1.0)
    has_row_gap(points, 1.0)
    swept_fits(points, points, 0.0, np.array([1.0, 2.0]), 1)
    green_block_means(np.zeros((4, 4, 3), np.uint8))
    quarter_means(np.zeros((4, 4), np.uint8))
    small = np.zeros((2, 2), np.uint8)
    coarse_regions(small, 1, 4, 4, 18.0, 0.15, 3, 6)


@njit(cache=True)
def _find(parent, i):
    """The root of ``i`` in a union-find forest, halving the path on the way."""
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


@njit(cache=True)
def _union(parent, a, b):
    """Join the sets of labels ``a`` and ``b`` (the smaller root becomes the root)."""
    a, b = _find(parent, a), _find(parent, b)
    if a < b:
        parent[b] = a
    elif b < a:
        parent[a] = b


@njit(cache=True)
def _column_runs(src, dst, rows, a, want):
    """``dst`` = whether each pixel's vertical window (rows y - a … y - a + rows - 1,
    clipped to the image) holds a pixel of ``src`` equal to ``want`` (``want`` 1: a
    dilation), or holds none that differ (``want`` 0: an erosion), by a running count
    per column slid down the rows."""
    h, w = src.shape
    run = np.zeros(w, np.int32)
    for y in range(min(h, rows - a - 1)):  # the rows already in row 0's window
        for x in range(w):
            run[x] += src[y, x] == want
    on = np.uint8(want == 1)
    for y in range(h):
        enter, leave = y - a + rows - 1, y - a - 1
        if enter < h:
            for x in range(w):
                run[x] += src[enter, x] == want
        if leave >= 0:
            for x in range(w):
                run[x] -= src[leave, x] == want
        for x in range(w):
            dst[y, x] = on if run[x] > 0 else 1 - on


@njit(cache=True)
def _closed_columns(lit, rows):
    """``lit`` (0/1) closed by a vertical line of ``rows`` pixels anchored at its
    middle, as ``cv2.morphologyEx(MORPH_CLOSE)`` closes it: dilation then erosion,
    each a running count per column (:func:`_column_runs`); pixels outside the image
    take part in neither (OpenCV's default morphology border)."""
    h, w = lit.shape
    a = rows // 2  # the kernel's anchor: row y's window is y - a … y - a + rows - 1
    dilated = np.empty((h, w), np.uint8)
    closed = np.empty((h, w), np.uint8)
    _column_runs(lit, dilated, rows, a, 1)
    _column_runs(dilated, closed, rows, a, 0)
    return closed


@njit(cache=True)
def split_level(roi, own, level, rows):
    """The parts of a candidate at one level of a split, in one call: the pixels of
    ``own`` (0/1) whose smoothed level ``roi`` (8-bit) exceeds ``level``, closed by a
    vertical line of ``rows`` pixels, labelled with 8-connectivity; returns the label
    count (background included), the label image (int32) and, per label, left, top,
    width, height and area as ``cv2.connectedComponentsWithStats`` reports them (but
    for row 0, the background's, left at zeros).

    It replaces a split's threshold, ``cv2.morphologyEx(MORPH_CLOSE)``,
    ``cv2.connectedComponents`` and stats pass, four calls a level on the windows of
    candidates that are no circle; its results are OpenCV's exactly (the closing of
    :func:`_closed_columns`, the labels of :func:`label_runs`).
    """
    h, w = roi.shape
    lit = np.zeros((h, w), np.uint8)
    for y in range(h):
        for x in range(w):
            lit[y, x] = own[y, x] != 0 and roi[y, x] > level
    return label_runs(_closed_columns(lit, rows))


@njit(cache=True)
def split_parts(roi, own, peak, shares, start, rows, k, least):
    """The first level of a split, from ``shares[start]`` on, that parts a candidate
    into two or more parts worth measuring, in one call: the level is ``base +
    share · (peak - base)``, ``base`` the level a twentieth of the candidate's own
    pixels (``own`` ≠ 0) of ``roi`` lie below; each level is cut by
    :func:`split_level` (``rows``: its vertical closing), and a part is worth
    measuring when it is a fair share of the whole (in frame px, ``k`` a pixel of
    ``roi``: 40 px or more, and ``least`` px long or more), not a fragment.

    Returns the level's index in ``shares`` (-1 when none parts it, or the candidate
    has no pixels), ``base``, the level's label image, and its parts' labels and
    stats (left, top, width, height, area, in ``roi``'s pixels)."""
    h, w = roi.shape
    counts = np.zeros(256, np.int64)
    inside = 0
    for y in range(h):
        for x in range(w):
            if own[y, x] > 0:
                counts[roi[y, x]] += 1
                inside += 1
    none = np.zeros((0, 5), np.int32)
    if inside == 0:
        return -1, 0.0, np.zeros((0, 0), np.int32), np.zeros(0, np.int32), none
    seen, base = 0, 255.0
    for level in range(256):
        seen += counts[level]
        if seen > inside // 20:
            base = float(level)
            break
    for i in range(start, shares.size):
        count, sub, stats = split_level(roi, own, base + shares[i] * (peak - base), rows)
        ids = np.empty(count, np.int32)
        m = 0
        for q in range(1, count):
            if k * k * stats[q, 4] >= 40 and k * max(stats[q, 2], stats[q, 3]) >= least:
                ids[m] = q
                m += 1
        if m >= 2:
            picked = np.empty((m, 5), np.int32)
            for j in range(m):
                picked[j] = stats[ids[j]]
            return i, base, sub, ids[:m].copy(), picked
    return -1, base, np.zeros((0, 0), np.int32), np.zeros(0, np.int32), none


@njit(cache=True)
def has_row_gap(ys, gap):
    """Whether two of the rows ``ys`` next to each other in order lie more than ``gap`` apart."""
    rows = np.sort(ys)
    for i in range(1, rows.size):
        if rows[i] - rows[i - 1] > gap:
            return True
    return False


@njit(cache=True)
def swept_fits(xs, ys, cy, sweeps, iterations):
    """The circles through the rim points with each row moved back towards ``cy`` by
    at most each of ``sweeps`` (px), fitted at once (:func:`fit_circles_grouped`);
    and the moved rows, sweep after sweep."""
    n, k = xs.size, sweeps.size
    all_xs = np.empty(n * k)
    all_ys = np.empty(n * k)
    group = np.empty(n * k, np.intp)
    for s in range(k):
        for i in range(n):
            dy = ys[i] - cy
            all_xs[s * n + i] = xs[i]
            all_ys[s * n + i] = ys[i] - min(max(dy, -sweeps[s]), sweeps[s])
            group[s * n + i] = s
    rows, has = fit_circles_grouped(all_xs, all_ys, group, k, iterations)
    return rows, has, all_ys


# --- the coarse pass (:mod:`.coarse`) -------------------------------------------------
# Its OpenCV version was eight calls on a few small images plus a strided copy of
# the green channel; their overheads and the copy's memory traffic cost more than
# the arithmetic. These give the same bytes (tested against that version).


@njit(cache=True)
def green_block_means(image):
    """2×2 means of a colour frame's green samples ``image[::2, ::2, 1]`` (8-bit,
    rounded as OpenCV's ``INTER_AREA`` halving rounds: ``(sum + 2) >> 2``), read in
    place: one pass over every other row, no copy of the samples."""
    h, w = (image.shape[0] + 1) // 4, (image.shape[1] + 1) // 4
    out = np.empty((h, w), np.uint8)
    for y in range(h):
        top, bottom = image[4 * y, :, 1], image[4 * y + 2, :, 1]
        dst = out[y]
        for x in range(w):
            s = np.int32(top[4 * x]) + np.int32(top[4 * x + 2]) + np.int32(bottom[4 * x]) + np.int32(bottom[4 * x + 2])
            dst[x] = (s + 2) >> 2
    return out


@njit(cache=True)
def quarter_means(image):
    """An 8-bit image (height and width multiples of 4) shrunk 4-fold by two 2×2
    halvings, each rounded as OpenCV's ``INTER_AREA`` halving rounds, in one pass:
    the bytes two ``cv2.resize`` calls give, without the half-size image between
    them (each pair of rows summed down the columns first, so the loops read
    neighbours, which vectorises)."""
    h, w = image.shape
    out = np.empty((h // 4, w // 4), np.uint8)
    pairs = np.empty(w, np.uint16)
    halves = np.empty((2, w // 2), np.uint16)
    two = np.uint16(2)
    for y in range(h // 4):
        for p in range(2):
            top, bottom = image[4 * y + 2 * p], image[4 * y + 2 * p + 1]
            for x in range(w):
                pairs[x] = np.uint16(top[x]) + np.uint16(bottom[x])
            half = halves[p]
            for x in range(w // 2):
                half[x] = (pairs[2 * x] + pairs[2 * x + 1] + two) >> two
        upper, lower, dst = halves[0], halves[1], out[y]
        for x in range(w // 4):
            dst[x] = (upper[2 * x] + upper[2 * x + 1] + lower[2 * x] + lower[2 * x + 1] + two) >> two
    return out


@njit(cache=True)
def _halve_rounded(src, h, w):
    """2×2 means of ``src[:2h, :2w]``, rounded as OpenCV's ``INTER_AREA`` halving."""
    out = np.empty((h, w), np.uint8)
    for y in range(h):
        a, b = src[2 * y], src[2 * y + 1]
        for x in range(w):
            s = np.int32(a[2 * x]) + np.int32(a[2 * x + 1]) + np.int32(b[2 * x]) + np.int32(b[2 * x + 1])
            out[y, x] = (s + 2) >> 2
    return out


@njit(cache=True)
def ceiling_and_excess(small, times):
    """The ceiling's blocks under ``small`` and its excess over them (as
    :func:`~.coarse.ceiling_map` describes: ``times`` 2×2 halvings into blocks, a 3×3
    erosion with replicated borders, spread back over ``small`` by
    :func:`nearest_block`); returns the blocks, the excess (saturating at 0), the
    highest excess and the blocks' mean."""
    h, w = small.shape
    bh, bw = max(1, h >> times), max(1, w >> times)
    level = small
    for t in range(times, 0, -1):  # rounded at every halving, as repeated INTER_AREA halvings are
        level = _halve_rounded(level, bh << (t - 1), bw << (t - 1))
    blocks = np.empty((bh, bw), np.uint8)
    total = 0.0
    for y in range(bh):
        for x in range(bw):
            m = level[y, x]
            for yy in range(max(0, y - 1), min(bh, y + 2)):
                for xx in range(max(0, x - 1), min(bw, x + 2)):
                    m = min(m, level[yy, xx])
            blocks[y, x] = m
            total += m
    excess = np.empty((h, w), np.uint8)
    ceiling = np.empty(w, np.uint8)  # one row of the ceiling, spread anew when its block row changes
    last = -1
    peak = np.uint8(0)
    for y in range(h):
        by = nearest_block(y, h, bh)
        if by != last:
            last = by
            for x in range(w):
                ceiling[x] = blocks[by, nearest_block(x, w, bw)]
        erow, srow = excess[y], small[y]
        for x in range(w):  # plain, unit-stride loops: LLVM vectorises them
            erow[x] = srow[x] - ceiling[x] if srow[x] > ceiling[x] else 0
        for x in range(w):
            peak = max(peak, erow[x])
    return blocks, excess, float(peak), total / (bh * bw)


@njit(cache=True)
def nearest_block(i, n, blocks):
    """The block (of ``blocks`` over ``n`` pixels) that pixel ``i`` reads, as OpenCV's
    ``INTER_NEAREST`` picks it: floor(i · blocks / n)."""
    return min(int(math.floor(i * (blocks / n))), blocks - 1)


@njit(cache=True)
def ceiling_level(blocks, h, w, scale, x, y):
    """The ceiling level at frame position (x, y) of a coarse map: its blocks over a
    shrunk frame of h × w pixels, ``scale`` frame pixels each (one call, where the
    two block lookups from Python were two)."""
    sy, sx = min(h - 1, max(0, int(y / scale))), min(w - 1, max(0, int(x / scale)))
    return float(blocks[nearest_block(sy, h, blocks.shape[0]), nearest_block(sx, w, blocks.shape[1])])


@njit(cache=True)
def closed_mask(excess, delta, rows):
    """1 where ``excess`` is above ``delta`` (as ``cv2.threshold`` compares an 8-bit
    image: above its floor), then closed along columns over ``rows`` rows (a
    ``rows``×1 ``MORPH_CLOSE`` anchored at its middle; the frame border neither
    adds nor removes)."""
    h, w = excess.shape
    level = math.floor(delta)
    above = np.empty((h, w), np.uint8)
    for y in range(h):
        for x in range(w):
            above[y, x] = 1 if excess[y, x] > level else 0
    return _closed_columns(above, rows)


@njit(cache=True)
def coarse_regions(small, times, averaged, scale, min_contrast, low_fraction, closing_rows, row_step):
    """The coarse pass on the shrunk frame ``small`` (``scale`` frame px a pixel, a
    mean of ``averaged`` × ``averaged`` frame pixels), in one call: the frame's pixel
    noise (neighbour differences on every ``row_step``-th row, :func:`neighbour_difference_median`,
    times ``averaged``: a mean of k×k pixels has 1/k of their noise), the ceiling's
    blocks and ``small``'s excess over them (:func:`ceiling_and_excess`, ``times``
    halvings), and, unless the highest excess is under ``min_contrast`` or five
    times the shrunk frame's noise, the regions more than the margin above the
    ceiling (the larger of those and ``low_fraction`` of the peak), closed along
    columns over ``closing_rows`` (:func:`closed_mask`) and labelled (:func:`label_runs`).

    Returns the noise, blocks, excess, peak and ceiling mean, whether anything stands
    out, and the labels and stats (empty when nothing does)."""
    noise = max(1.0, 1.4826 * neighbour_difference_median(small, row_step) / math.sqrt(2.0)) * averaged
    blocks, excess, peak, background = ceiling_and_excess(small, times)
    small_noise = noise / scale
    if peak < max(min_contrast, 5 * small_noise):
        return noise, blocks, excess, peak, background, False, np.zeros((0, 0), np.int32), np.zeros((1, 5), np.int32)
    delta = max(min_contrast, 5 * small_noise, low_fraction * peak)
    _, labels, stats = label_runs(closed_mask(excess, delta, closing_rows))
    return noise, blocks, excess, peak, background, True, labels, stats


@njit(cache=True)
def tilted_panels(labels, stats, ids, min_aspect, min_tilt, tol_px, tol_rel, min_share):
    """Which of the components ``ids`` of a label image (stats as
    ``cv2.connectedComponentsWithStats`` gives them) are tilted panels: elongated
    (principal axes of the pixels' second moments at least ``min_aspect`` apart) at
    a tilt of at least ``min_tilt`` (radians) from the rows and columns, with at
    least ``min_share`` of the row ends within ``tol_px + tol_rel · short side`` of
    the sides of the box the principal axes put round them. A node is a disk (no
    aspect) and its stripes lie along the rows; a tilted panel is a rectangle that
    neither is. Row ends on the image border are left out (the border cuts them)."""
    h, w = labels.shape
    out = np.zeros(ids.size, np.bool_)
    for k in range(ids.size):
        q = ids[k]
        x0, y0, bw, bh = stats[q, 0], stats[q, 1], stats[q, 2], stats[q, 3]
        n = 0.0
        sx = sy = sxx = syy = sxy = 0.0
        for y in range(y0, y0 + bh):
            for x in range(x0, x0 + bw):
                if labels[y, x] == q:
                    n += 1.0
                    sx += x
                    sy += y
                    sxx += x * x
                    syy += y * y
                    sxy += x * y
        if n < 8:
            continue
        mx, my = sx / n, sy / n
        a, b, c = sxx / n - mx * mx, sxy / n - mx * my, syy / n - my * my
        half = math.sqrt(max(0.25 * (a - c) ** 2 + b * b, 0.0))
        big, small = 0.5 * (a + c) + half, 0.5 * (a + c) - half
        if small <= 0.0 or big < min_aspect * min_aspect * small:
            continue
        theta = 0.5 * math.atan2(2.0 * b, a - c)  # the long axis, from the x axis
        tilt = abs(theta) % (0.5 * math.pi)
        if min(tilt, 0.5 * math.pi - tilt) < min_tilt:
            continue
        ct, st = math.cos(theta), math.sin(theta)
        # Row ends, rotated onto the principal axes.
        us = np.empty(2 * bh)
        vs = np.empty(2 * bh)
        m = 0
        for y in range(y0, y0 + bh):
            left, right = -1, -1
            for x in range(x0, x0 + bw):
                if labels[y, x] == q:
                    if left < 0:
                        left = x
                    right = x
            if left < 0:
                continue
            for x in (left - 0.5, right + 0.5):  # the pixel's outer edge
                if x < 0.5 or x > w - 0.5:
                    continue
                dx, dy = x - mx, y - my
                us[m] = dx * ct + dy * st
                vs[m] = dy * ct - dx * st
                m += 1
        if m < 8:
            continue
        u0, u1, v0, v1 = us[:m].min(), us[:m].max(), vs[:m].min(), vs[:m].max()
        tol = tol_px + tol_rel * min(u1 - u0, v1 - v0)
        near = 0
        for i in range(m):
            if min(us[i] - u0, u1 - us[i], vs[i] - v0, v1 - vs[i]) <= tol:
                near += 1
        out[k] = near >= min_share * m
    return out


@njit(cache=True)
def label_runs(mask):
    """8-way connected components of a sparse 0/1 mask, labelled by its runs: each
    row's runs of ones, joined to the runs of the row above that touch them (a
    column apart at most), by union-find. Returns the label count (background
    included), the label image (int32) and the stats of ``cv2.connectedComponentsWithStats``
    (left, top, width, height, area; but for row 0, the background's, left at zeros).

    Labels are numbered as OpenCV's block-based labelling (BBDT / Spaghetti) meets
    the components, by their first 2×2 block, row pair by row pair, so the results
    are OpenCV's exactly; on sparse masks (the coarse pass's, a split's) it touches
    each pixel once in a tight scan where OpenCV's labelling and stats pass cost
    several times more.
    """
    h, w = mask.shape
    # Runs: row, first and last column, found by a scan for changes.
    cap = (h * (w + 1)) // 2 + 1
    run_y = np.empty(cap, np.int32)
    run_a = np.empty(cap, np.int32)
    run_b = np.empty(cap, np.int32)
    row_start = np.empty(h + 1, np.int32)
    # A byte at a time the scan took 0.7 ns a pixel, most of the coarse labelling's
    # time; rows of whole 8-byte words (every candidate map of a usual frame) skip
    # their empty words, and their empty rows, at a word a step.
    words = mask.reshape(-1).view(np.uint64) if w % 8 == 0 else np.empty(0, np.uint64)
    per_row = w // 8 if words.size else 0
    n = 0
    for y in range(h):
        row_start[y] = n
        src = mask[y]
        x = 0
        if per_row:
            base = y * per_row
            lit = np.uint64(0)
            for j in range(base, base + per_row):
                lit |= words[j]
            if lit == 0:
                continue
        while x < w:
            if src[x] == 0:
                if per_row and x % 8 == 0 and words[y * per_row + x // 8] == 0:
                    x += 8
                else:
                    x += 1
                continue
            a = x
            while x < w and src[x] != 0:
                x += 1
            run_y[n], run_a[n], run_b[n] = y, a, x - 1
            n += 1
    row_start[h] = n
    parent = np.arange(n).astype(np.int32)
    for y in range(1, h):
        j, j_end = row_start[y - 1], row_start[y]
        for i in range(row_start[y], row_start[y + 1]):
            # Runs of the row above ending left of this one (less a column) never touch later ones either.
            while j < j_end and run_b[j] < run_a[i] - 1:
                j += 1
            k = j
            while k < j_end and run_a[k] <= run_b[i] + 1:
                _union(parent, i, k)
                k += 1
    area = np.zeros(n, np.int32)
    x_lo = np.full(n, w, np.int32)
    x_hi = np.full(n, -1, np.int32)
    y_lo = np.full(n, h, np.int32)
    y_hi = np.full(n, -1, np.int32)
    block = np.full(n, np.int64(h) * w + w, np.int64)
    for i in range(n):
        r = _find(parent, i)
        area[r] += run_b[i] - run_a[i] + 1
        x_lo[r] = min(x_lo[r], run_a[i])
        x_hi[r] = max(x_hi[r], run_b[i])
        y_lo[r] = min(y_lo[r], run_y[i])
        y_hi[r] = max(y_hi[r], run_y[i])
        block[r] = min(block[r], (run_y[i] >> 1) * w + (run_a[i] >> 1))
    roots = np.empty(n, np.int64)
    m = 0
    for i in range(n):
        if parent[i] == i:
            roots[m] = i
            m += 1
    roots = roots[:m][np.argsort(block[roots[:m]], kind="mergesort")]
    count = m + 1
    final = np.zeros(n, np.int32)
    stats = np.zeros((count, 5), np.int32)
    for f in range(1, count):
        r = roots[f - 1]
        final[r] = f
        stats[f, 0], stats[f, 1] = x_lo[r], y_lo[r]
        stats[f, 2], stats[f, 3] = x_hi[r] - x_lo[r] + 1, y_hi[r] - y_lo[r] + 1
        stats[f, 4] = area[r]
    labels = np.zeros((h, w), np.int32)
    for i in range(n):
        f = final[_find(parent, i)]
        row = labels[run_y[i]]
        for x in range(run_a[i], run_b[i] + 1):
            row[x] = f
    return count, labels, stats
