"""Render one camera frame of a ceiling scene, with its ground truth.

The physics, in the order light meets the sensor:

1. each source (node, fixture, reflection) has a shape on the ceiling, projected
   with the camera model of docs/camera-model.md, and a waveform in time;
2. the lens blurs the shapes (a small PSF) and scatters a little of every source's
   light into a wide halo around it (veiling glare); both reach a pixel while *its*
   row is exposing, so halos carry the same stripes as the node;
3. row ``r`` integrates from ``t0 + r·row_time`` for ``exposure`` (rolling shutter);
4. the signal is ``irradiance · exposure · gain``, with shot and read noise;
5. charge above the full well spills to neighbours (blooming; none from beyond the
   sensor's edge, where there are no pixels), then the ADC clips to 8 bits; the
   frame is encoded to PNG or JPEG.

Ground truth records every node's circle, its box clipped to the frame, and how
much of it is visible (in the frame and lit), so that an evaluation can ignore a
node that no detector could see (entirely dark between stripes, or almost all
outside the frame).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from detection.camera import Camera, Pose, project
from detection.render.physics import Waveform, row_means

# A node is "visible" where its row signal stands this far above the background
# (as a fraction of the unclipped on-level, and in DN): a detector cannot be
# asked to find a node whose light was off for every row it covers.
LIT_FRACTION = 0.25
LIT_MIN_DN = 25.0
# Ground truth below this visible fraction of the full disk is "ignore": neither a
# miss when not found nor a false alarm when found.
MIN_VISIBLE_FRACTION = 0.3
# A node's recorded stripe contrast is what this many of its stripe periods keep: the
# periods a frame must show for its stripes to count as resolved
# (``detection.evaluation.RESOLVE_MIN_PERIODS``).
CONTRAST_PERIODS = 3


@dataclass
class Source:
    """A light on the ceiling: a node, a fixture that is not a node, or a reflection.

    ``shape``: ``disk`` (radius ``size[0]`` m), ``rect`` (half sizes ``size`` m,
    angle ``angle`` rad on the ceiling) or ``ellipse`` (half axes ``size``).
    ``brightness``: radiance relative to the scene's reference node (1.0).
    ``blur_px``: extra optical blur (reflections are soft).
    """

    kind: str  # "node" | "fixture" | "reflection"
    name: str
    x: float
    y: float
    shape: str
    size: tuple[float, float]
    wave: Waveform
    brightness: float = 1.0
    angle: float = 0.0
    blur_px: float = 0.0
    falloff: float = 0.12  # diffuser: edge is this much dimmer than the centre


@dataclass
class Optics:
    """Lens and sensor non-idealities of one frame."""

    psf_sigma_px: float = 0.8
    halo_fraction: float = 0.02  # share of a source's light scattered into its halo
    halo_sigma_rel: float = 1.0  # halo width relative to the source's radius
    bloom: float = 0.3  # share of excess charge that spills to neighbours
    read_noise_dn: float = 1.5
    shot_noise_k: float = 0.08  # variance per DN of signal, scaled by gain
    background_dn: float = 12.0  # ceiling level at this exposure and gain
    background_texture: float = 0.25
    vignetting: float = 0.25
    jpeg_quality: int | None = 90  # None: PNG
    tint: tuple[float, float, float] = (1.0, 1.0, 1.0)  # B, G, R gains


@dataclass
class Exposure:
    """Camera settings of one frame."""

    width: int
    height: int
    camera: Camera  # focal_px, cx, cy, row_time_us, height_m, exposure_us
    level_dn: float  # signal of the reference node fully on (may exceed 255: saturation)
    t0_s: float = 0.0


@dataclass
class RenderedFrame:
    """The encoded frame, its decoded pixels and its ground truth."""

    image: np.ndarray  # BGR uint8, what was encoded (before compression)
    encoded: bytes
    extension: str  # ".jpg" | ".png"
    objects: list[dict] = field(default_factory=list)
    distractors: list[dict] = field(default_factory=list)


def _shape_alpha(src: Source, uu: np.ndarray, vv: np.ndarray, u0: float, v0: float, k: float, img_angle: float):
    """Anti-aliased coverage (0–1) and diffuser profile of a source on a pixel grid."""
    du = uu - u0
    dv = vv - v0
    if src.shape == "disk":
        r = src.size[0] * k
        d = np.sqrt(du * du + dv * dv)
        alpha = np.clip(r + 0.5 - d, 0.0, 1.0)
        profile = 1.0 - src.falloff * np.clip(d / max(r, 1e-6), 0.0, 1.0) ** 2
        return alpha * profile
    c, s = math.cos(img_angle), math.sin(img_angle)
    p = c * du + s * dv
    q = -s * du + c * dv
    a, b = src.size[0] * k, src.size[1] * k
    if src.shape == "rect":
        outside = np.maximum(np.abs(p) - a, np.abs(q) - b)
        return np.clip(0.5 - outside, 0.0, 1.0)
    if src.shape == "ellipse":
        d = np.sqrt((p / a) ** 2 + (q / b) ** 2)
        return np.clip((1.0 - d) * min(a, b) + 0.5, 0.0, 1.0)
    raise ValueError(f"unknown shape {src.shape!r}")


def _extent_px(src: Source, k: float) -> float:
    if src.shape == "disk":
        return src.size[0] * k
    return math.hypot(src.size[0], src.size[1]) * k


def render_frame(
    sources: list[Source],
    pose: Pose,
    exposure: Exposure,
    optics: Optics,
    rng: np.random.Generator,
) -> RenderedFrame:
    """Render ``sources`` seen from ``pose``; returns pixels, bytes and ground truth."""
    cam = exposure.camera
    W, H = exposure.width, exposure.height
    k = cam.focal_px / cam.height_m
    row_time = float(cam.row_time_us)
    exp_us = float(cam.exposure_us)
    # Signal per unit "radiance·wave": the reference node fully on gives level_dn.
    scale = exposure.level_dn

    signal = _background(W, H, optics, rng)
    objects: list[dict] = []
    distractors: list[dict] = []

    for src in sources:
        u0, v0 = (float(a) for a in project(cam, pose, src.x, src.y))
        ext = _extent_px(src, k)
        halo_sigma = min(80.0, max(2.0, optics.halo_sigma_rel * ext))
        blur = math.hypot(optics.psf_sigma_px, src.blur_px)
        margin = 3.0 * max(halo_sigma if optics.halo_fraction > 0 else 0.0, blur) + 2.0
        x0 = max(0, int(math.floor(u0 - ext - margin)))
        x1 = min(W, int(math.ceil(u0 + ext + margin)) + 1)
        y0 = max(0, int(math.floor(v0 - ext - margin)))
        y1 = min(H, int(math.ceil(v0 + ext + margin)) + 1)
        if x0 >= x1 or y0 >= y1:
            continue
        # Render on a padded grid so blurs near the frame edge see the light beyond it.
        pad = int(math.ceil(margin))
        gx = np.arange(x0 - pad, x1 + pad, dtype=np.float32)
        gy = np.arange(y0 - pad, y1 + pad, dtype=np.float32)
        uu, vv = np.meshgrid(gx, gy)
        img_angle = src.angle - pose.yaw
        shape = _shape_alpha(src, uu, vv, u0, v0, k, img_angle).astype(np.float32)
        sharp = cv2.GaussianBlur(shape, (0, 0), blur) if blur > 0.05 else shape
        light = sharp * (1.0 - optics.halo_fraction)
        if optics.halo_fraction > 0:
            halo = _wide_blur(shape, halo_sigma)
            # The blur keeps the light's total: the halo takes its share from the sharp image.
            light = light + optics.halo_fraction * halo
        light = light[pad:-pad, pad:-pad]
        rows = np.arange(y0, y1)
        mod = row_means(src.wave, rows, exposure.t0_s, row_time, exp_us).astype(np.float32)
        signal[y0:y1, x0:x1] += light * (mod[:, None] * (scale * src.brightness))

        entry = {
            "kind": src.kind,
            "name": src.name,
            "center": [round(u0, 3), round(v0, 3)],
        }
        if src.kind == "node":
            entry.update(_node_truth(src, u0, v0, ext, W, H, mod, rows, scale, optics, row_time))
            objects.append(entry)
        else:
            entry["bbox"] = _clip_box(u0 - ext, v0 - ext, u0 + ext, v0 + ext, W, H)
            distractors.append(entry)

    pixels = _sensor(signal, optics, rng)
    bgr = np.stack([np.clip(pixels * t, 0, 255) for t in optics.tint], axis=-1).astype(np.uint8)
    if optics.jpeg_quality is None:
        ok, buf = cv2.imencode(".png", bgr, [cv2.IMWRITE_PNG_COMPRESSION, 1])
        ext_name = ".png"
    else:
        ok, buf = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, int(optics.jpeg_quality)])
        ext_name = ".jpg"
    if not ok:  # pragma: no cover - OpenCV always encodes a valid uint8 array
        raise RuntimeError("could not encode the rendered frame")
    return RenderedFrame(bgr, buf.tobytes(), ext_name, objects, distractors)


def _wide_blur(image: np.ndarray, sigma: float) -> np.ndarray:
    """A Gaussian blur of large sigma, computed on a decimated copy (it is smooth anyway)."""
    step = int(sigma // 4)
    if step < 2:
        return cv2.GaussianBlur(image, (0, 0), sigma)
    h, w = image.shape
    small = cv2.resize(image, (max(1, w // step), max(1, h // step)), interpolation=cv2.INTER_AREA)
    small = cv2.GaussianBlur(small, (0, 0), sigma / step)
    return cv2.resize(small, (w, h), interpolation=cv2.INTER_LINEAR)


def _clip_box(x0: float, y0: float, x1: float, y1: float, W: int, H: int) -> list[float] | None:
    cx0, cy0 = max(0.0, x0), max(0.0, y0)
    cx1, cy1 = min(float(W), x1), min(float(H), y1)
    if cx1 <= cx0 or cy1 <= cy0:
        return None
    return [round(cx0, 2), round(cy0, 2), round(cx1 - cx0, 2), round(cy1 - cy0, 2)]


def _node_truth(src, u0, v0, r, W, H, mod, rows, scale, optics, row_time_us) -> dict:
    """Box, circle and visibility of a node in this frame."""
    box = _clip_box(u0 - r, v0 - r, u0 + r, v0 + r, W, H)
    full_area = math.pi * r * r
    # Pixels of the disk inside the frame, per row, and whether each row is lit.
    ys = np.arange(max(0, int(v0 - r)), min(H, int(v0 + r) + 1))
    chord = np.sqrt(np.clip(r * r - (ys + 0.0 - v0) ** 2, 0.0, None))
    left = np.clip(u0 - chord, 0.0, W)
    right = np.clip(u0 + chord, 0.0, W)
    in_frame = np.clip(right - left, 0.0, None)
    level = scale * src.brightness
    lit_rows = np.zeros(ys.shape, dtype=bool)
    row_mod = np.zeros(ys.shape)
    if ys.size:
        row_mod = np.interp(ys, rows, mod)
        row_signal = row_mod * level
        lit_rows = (row_signal >= max(LIT_MIN_DN, LIT_FRACTION * min(level, 255.0))) & (
            row_signal >= optics.background_dn * 0.5 + LIT_MIN_DN
        )
    period_rows = 1e6 / (src.wave.frequency_hz * row_time_us) if src.wave.frequency_hz > 0 else math.inf
    contrast = _recorded_contrast(src.wave, row_mod * level, level, optics, period_rows) if ys.size else 0.0
    in_area = float(in_frame.sum())
    lit_area = float(in_frame[lit_rows].sum())
    visible = lit_area / full_area if full_area > 0 else 0.0
    return {
        "bbox": box,
        "radius": round(r, 3),
        "in_frame_fraction": round(in_area / full_area, 4) if full_area else 0.0,
        "visible_fraction": round(visible, 4),
        "ignore": bool(box is None or visible < MIN_VISIBLE_FRACTION),
        "fingerprint": {
            "modulation": src.wave.kind,
            "frequency_hz": src.wave.frequency_hz,
            "duty_cycle": src.wave.duty if src.wave.kind == "pwm" else 0.5,
        },
        "saturated": bool(level > 255.0),
        "on_level_dn": round(float(level), 1),  # its signal fully on, before clipping
        # Peak-to-peak of its rows as recorded (exposure blur, blooming and 8-bit
        # clipping applied), relative to its light's own swing clipped the same way:
        # what CONTRAST_PERIODS of its stripe periods keep.
        "stripe_contrast": round(float(contrast), 4),
    }


def _recorded_contrast(
    wave, row_signal: np.ndarray, level: float, optics: Optics, period_rows: float = math.inf
) -> float:
    """What the sensor keeps of a node's stripes: its row signal with the column
    blooming of :func:`_sensor` and the full-scale clip, peak to peak, over the swing
    of the light itself (instantaneous off to on) clipped alike.

    Where the rows hold CONTRAST_PERIODS whole periods of ``period_rows`` rows or
    more, it is the contrast that that many periods keep (the CONTRAST_PERIODS-th
    best period's): far over full scale, blooming fills the dips inside the disk but
    the one at its top or bottom edge, where charge spills in from one side only,
    and one dip is no stripe pattern a frame resolves."""
    sig = np.asarray(row_signal, dtype=np.float32).reshape(-1, 1)
    excess = np.maximum(sig - 255.0, 0.0)
    if optics.bloom > 0 and float(excess.max()) > 0:
        # Its ends are mirrored, unlike the sensor's edge in _sensor: the resolvable rule
        # was set with ends that bloom like the rows inside (with no charge beyond them,
        # 14 hard sets counted 671 resolvable nodes instead of 621, half the new ones unread).
        sig = sig + optics.bloom * _bloom_spill(excess, cv2.BORDER_REFLECT_101)
    sig = np.clip(sig, 0.0, 255.0)
    if wave.kind == "sin":
        lo, hi = wave.offset - abs(wave.amplitude), wave.offset + abs(wave.amplitude)
    elif wave.kind == "pwm":
        lo, hi = 0.0, 1.0
    else:
        return 0.0
    full = min(255.0, hi * level) - min(255.0, lo * level)
    if full <= 1e-6:
        return 0.0
    sig = sig.ravel()
    periods = int(sig.size // period_rows) if math.isfinite(period_rows) else 0
    if periods < CONTRAST_PERIODS:
        return float((sig.max() - sig.min()) / full)
    # Consecutive whole periods from the first row: each holds a full swing of a steady
    # pattern, whatever its phase.
    edges = np.round(np.arange(periods + 1) * period_rows).astype(int)
    swings = sorted(
        (float(sig[a:b].max() - sig[a:b].min()) for a, b in zip(edges[:-1], edges[1:], strict=True)), reverse=True
    )
    return swings[CONTRAST_PERIODS - 1] / full


def _background(W: int, H: int, optics: Optics, rng: np.random.Generator) -> np.ndarray:
    """A dim ceiling: smooth texture and vignetting, in DN."""
    coarse = rng.normal(0.0, 1.0, size=(6, 8)).astype(np.float32)
    texture = cv2.resize(coarse, (W, H), interpolation=cv2.INTER_CUBIC)
    yy, xx = np.mgrid[0:H, 0:W].astype(np.float32)
    rr = ((xx - W / 2) / (W / 2)) ** 2 + ((yy - H / 2) / (H / 2)) ** 2
    vig = 1.0 - optics.vignetting * rr / 2.0
    return optics.background_dn * vig * np.clip(1.0 + optics.background_texture * texture, 0.2, None)


def _sensor(signal: np.ndarray, optics: Optics, rng: np.random.Generator) -> np.ndarray:
    """Noise, blooming and 8-bit clipping of a signal in DN."""
    var = optics.read_noise_dn**2 + optics.shot_noise_k * np.maximum(signal, 0.0)
    noisy = signal + rng.standard_normal(signal.shape, dtype=np.float32) * np.sqrt(var)
    full_well = 255.0
    excess = np.maximum(noisy - full_well, 0.0)
    if optics.bloom > 0 and float(excess.max()) > 0:
        # Beyond the sensor's edge there are no pixels, and no charge to spill from them.
        noisy = noisy + optics.bloom * _bloom_spill(excess, cv2.BORDER_CONSTANT)
    return np.clip(noisy, 0.0, 255.0)


def _bloom_spill(excess: np.ndarray, border: int) -> np.ndarray:
    """Excess charge spread to the neighbours: mostly along the column (CMOS
    blooming), a little sideways; ``border``: what lies beyond the array's edge."""
    return cv2.GaussianBlur(excess, (0, 0), sigmaX=1.0, sigmaY=2.5, borderType=border)
