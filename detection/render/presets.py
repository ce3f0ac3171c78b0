"""Scene and camera samplers: ``thesis`` (the testbed of thesis Table 6.1), ``hard``
and ``phone`` (a full-resolution 33 MP phone photograph of striped ceiling LEDs).

Both draw every frame from a NumPy generator, so a dataset is a pure function of
its seed. The physical figures (ceiling height, node size, row times, exposures)
are plausible for a low testbed ceiling and an ordinary CMOS webcam; they are
documented here rather than tuned per detector.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from detection.camera import Camera, Pose
from detection.lights import NodeLight
from detection.render.frame import Exposure, Optics, Source
from detection.render.physics import Waveform

PRESETS = ("thesis", "hard", "phone")


@dataclass
class FrameSpec:
    """Everything needed to render one frame and to know its truth."""

    sources: list[Source]
    nodes: list[NodeLight]  # the testbed's nodes with their applied lights
    pose: Pose
    exposure: Exposure
    optics: Optics
    meta: dict


def node_wave(modulation: str, frequency_hz: float, duty: float, phase: float, depth: float = 1.0) -> Waveform:
    """A node's light: PWM on/off, or a sine between (1−depth)/2 and (1+depth)/2."""
    if modulation == "pwm":
        return Waveform("pwm", frequency_hz=frequency_hz, duty=duty, phase=phase)
    return Waveform("sin", frequency_hz=frequency_hz, offset=0.5, amplitude=0.5 * depth, phase=phase)


# --- thesis: three nodes, a 75 cm grid at 10 cm steps, Table 6.1 sessions ---------

THESIS_NODES = (("N1", 0.15, 0.20), ("N2", 0.52, 0.12), ("N3", 0.36, 0.52))
THESIS_RADIUS_M = 0.06
THESIS_HEIGHT_M = 1.1
THESIS_FOCAL_PX = 560.0
THESIS_ROW_TIME_US = 40.0
# (frequencies of N1..N3, duty, robot phase, grid shift in steps, images): Table 6.1.
THESIS_SESSIONS = (
    ((100, 200, 300), 0.2, "aligned", (0.0, 0.0), 49),
    ((100, 200, 300), 0.5, "aligned", (0.0, 0.0), 49),
    ((100, 200, 300), 0.8, "aligned", (0.0, 0.0), 49),
    ((100, 200, 300), 0.2, "perp", (0.0, 0.5), 49),
    ((100, 200, 300), 0.5, "perp", (0.5, 0.5), 49),
    ((1000, 2000, 3000), 0.8, "perp", (0.5, 0.0), 49),
    ((1000, 2000, 3000), 0.8, "random", (0.5, 0.0), 57),
)


def _thesis_frame(rng: np.random.Generator) -> FrameSpec:
    weights = np.array([s[4] for s in THESIS_SESSIONS], dtype=float)
    si = int(rng.choice(len(THESIS_SESSIONS), p=weights / weights.sum()))
    freqs, duty, phase_kind, shift, _ = THESIS_SESSIONS[si]
    gx, gy = rng.integers(0, 7, size=2)
    x = 0.10 * (gx + shift[0])
    y = 0.10 * (gy + shift[1])
    yaw = {"aligned": 0.0, "perp": math.pi / 2, "random": float(rng.uniform(-math.pi, math.pi))}[phase_kind]
    # A robot never stands exactly on its mark.
    pose = Pose(x + rng.normal(0, 0.005), y + rng.normal(0, 0.005), yaw + rng.normal(0, 0.01))

    nodes, sources = [], []
    for (name, nx, ny), f in zip(THESIS_NODES, freqs, strict=True):
        nodes.append(NodeLight(name, nx, ny, "pwm", float(f), duty))
        wave = node_wave("pwm", float(f), duty, float(rng.uniform()))
        sources.append(
            Source("node", name, nx, ny, "disk", (THESIS_RADIUS_M, THESIS_RADIUS_M), wave, float(rng.uniform(0.9, 1.1)))
        )
    # The one glossy spot of the testbed frame mirrors N1 (thesis Fig. 6.11d).
    sources.append(
        Source(
            "reflection",
            "N1~",
            0.62,
            0.58,
            "ellipse",
            (0.045, 0.03),
            sources[0].wave,
            brightness=float(rng.uniform(0.06, 0.15)),
            angle=0.4,
            blur_px=float(rng.uniform(4.0, 7.0)),
        )
    )
    # The robot's webcam auto-exposes anywhere from a short VLP exposure (stripes
    # sharp) to a long indoor one (stripes washed out, nodes saturated, halos: the
    # thesis's Fig. 6.11); its gain makes up only part of a short exposure.
    exposure_us = float(np.exp(rng.uniform(np.log(100.0), np.log(10000.0))))
    camera = Camera(THESIS_FOCAL_PX, 319.5, 239.5, THESIS_ROW_TIME_US, THESIS_HEIGHT_M, exposure_us)
    level = float(rng.uniform(180.0, 450.0)) * (exposure_us / 1000.0) ** 0.5
    optics = Optics(
        psf_sigma_px=float(rng.uniform(0.6, 1.0)),
        halo_fraction=float(rng.uniform(0.02, 0.08)),
        halo_sigma_rel=float(rng.uniform(0.3, 0.8)),
        bloom=0.3,
        read_noise_dn=float(rng.uniform(1.0, 2.5)),
        background_dn=float(rng.uniform(8.0, 30.0)),
        jpeg_quality=int(rng.integers(85, 96)),
    )
    exposure = Exposure(640, 480, camera, level, t0_s=float(rng.uniform(0, 1)))
    meta = {"preset": "thesis", "session": si + 1, "phase": phase_kind}
    return FrameSpec(sources, nodes, pose, exposure, optics, meta)


# --- hard: three to eight nodes, two resolutions, every nuisance -------------------


def _plan_fingerprints(n: int, rng: np.random.Generator) -> list[tuple[str, float, float]]:
    """Unique fingerprints: frequencies a geometric step apart, random duties, some sines."""
    base = float(rng.uniform(600.0, 1500.0))
    step = float(rng.uniform(1.22, 1.4))
    freqs = [base * step**i for i in range(n)]
    rng.shuffle(freqs)
    plan = []
    for f in freqs:
        if rng.uniform() < 0.25:
            plan.append(("sin", round(f), 0.5))
        else:
            plan.append(("pwm", round(f), float(rng.choice([0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8]))))
    return plan


def _hard_frame(rng: np.random.Generator) -> FrameSpec:
    W, H = ((640, 480), (1280, 720))[int(rng.integers(0, 2))]
    hfov = math.radians(float(rng.uniform(55.0, 75.0)))
    focal = (W / 2) / math.tan(hfov / 2)
    radius_m = float(rng.uniform(0.03, 0.08))
    # Ceiling height so a node spans 8–55 px of radius.
    r_px = float(np.exp(rng.uniform(np.log(8.0), np.log(55.0)))) * (W / 1280) ** 0.3
    r_px = max(8.0, r_px)
    height_m = radius_m * focal / r_px
    k = focal / height_m
    fw, fh = W / k, H / k  # footprint in metres

    n = int(rng.integers(3, 9))
    plan = _plan_fingerprints(n, rng)
    # Nodes spread over about one footprint around the camera, never overlapping.
    pose = Pose(0.0, 0.0, float(rng.uniform(-math.pi, math.pi)))
    spread = 0.6 * max(fw, fh)
    positions: list[tuple[float, float]] = []
    tries = 0
    while len(positions) < n and tries < 500:
        tries += 1
        p = (float(rng.uniform(-spread, spread)), float(rng.uniform(-spread, spread)))
        if all(math.hypot(p[0] - q[0], p[1] - q[1]) > 3.2 * radius_m for q in positions):
            positions.append(p)
    nodes, sources = [], []
    brightness = float(rng.uniform(0.7, 1.0))
    for i, ((mod, f, duty), (nx, ny)) in enumerate(zip(plan, positions, strict=False)):
        name = f"node-{i + 1}"
        nodes.append(NodeLight(name, nx, ny, mod, float(f), duty))
        wave = node_wave(mod, float(f), duty, float(rng.uniform()), float(rng.uniform(0.8, 1.0)))
        sources.append(
            Source(
                "node", name, nx, ny, "disk", (radius_m, radius_m), wave, brightness * float(rng.uniform(0.85, 1.15))
            )
        )

    # Fixtures that are not nodes: panels and tubes, steady or with a mains ripple.
    for j in range(int(rng.integers(0, 4))):
        long_side = radius_m * float(rng.uniform(1.5, 5.0))
        short_side = long_side / float(rng.uniform(1.0, 6.0))
        ripple = float(rng.uniform(0.0, 0.3)) if rng.uniform() < 0.5 else 0.0
        wave = Waveform("sin", 100.0, offset=1.0 - ripple, amplitude=ripple, phase=float(rng.uniform()))
        spot = _free_spot(rng, positions, spread, math.hypot(long_side, short_side) + 2.0 * radius_m)
        if spot is None:
            continue
        fx, fy = spot
        sources.append(
            Source(
                "fixture",
                f"fixture-{j + 1}",
                fx,
                fy,
                "rect",
                (long_side, short_side),
                wave,
                brightness=float(rng.uniform(0.4, 1.2)),
                angle=float(rng.uniform(0, math.pi)),
            )
        )
    # Reflections of nodes on glossy surfaces: dimmer, soft, a little stretched.
    for _ in range(int(rng.integers(0, 3))):
        src = sources[int(rng.integers(0, len(nodes)))]
        aspect = float(rng.uniform(1.0, 1.8))
        spot = _free_spot(rng, positions, spread, (2.0 + aspect) * radius_m)
        if spot is None:
            continue
        fx, fy = spot
        sources.append(
            Source(
                "reflection",
                f"{src.name}~",
                fx,
                fy,
                "ellipse",
                (radius_m * aspect, radius_m),
                src.wave,
                brightness=src.brightness * float(rng.uniform(0.04, 0.2)),
                angle=float(rng.uniform(0, math.pi)),
                blur_px=max(3.0, float(rng.uniform(0.15, 0.45)) * r_px),
            )
        )

    row_time = float(rng.uniform(10.0, 30.0) if W == 1280 else rng.uniform(20.0, 50.0))
    exposure_us = float(np.exp(rng.uniform(np.log(50.0), np.log(20000.0))))
    camera = Camera(
        focal,
        (W - 1) / 2 + float(rng.normal(0, 4)),
        (H - 1) / 2 + float(rng.normal(0, 4)),
        row_time,
        height_m,
        exposure_us,
    )
    # Auto-gain holds the level in a band; long exposures still end up overexposed.
    level = float(np.exp(rng.uniform(np.log(120.0), np.log(3500.0))))
    jpeg = int(rng.integers(50, 96)) if rng.uniform() < 0.75 else None
    optics = Optics(
        psf_sigma_px=float(rng.uniform(0.6, 1.3)),
        halo_fraction=float(rng.uniform(0.0, 0.15)),
        halo_sigma_rel=float(rng.uniform(0.2, 1.2)),
        bloom=float(rng.uniform(0.1, 0.6)),
        read_noise_dn=float(rng.uniform(1.0, 5.0)),
        shot_noise_k=float(rng.uniform(0.05, 0.3)),
        background_dn=float(rng.uniform(3.0, 40.0)),
        background_texture=float(rng.uniform(0.05, 0.25)),
        vignetting=float(rng.uniform(0.0, 0.5)),
        jpeg_quality=jpeg,
        tint=(float(rng.uniform(0.9, 1.05)), 1.0, float(rng.uniform(0.9, 1.05))),
    )
    # The robot wanders: offset the pose so nodes come and go, and some sit on the edge.
    pose = Pose(float(rng.uniform(-0.4, 0.4)) * fw, float(rng.uniform(-0.4, 0.4)) * fh, pose.yaw)
    exposure = Exposure(W, H, camera, level, t0_s=float(rng.uniform(0, 1)))
    meta = {"preset": "hard", "nodes": n}
    return FrameSpec(sources, nodes, pose, exposure, optics, meta)


def _free_spot(rng, positions, spread, clearance) -> tuple[float, float] | None:
    """A ceiling spot at least ``clearance`` from every node, or None: luminaires
    do not overlap on a real ceiling."""
    for _ in range(200):
        p = (float(rng.uniform(-spread, spread)), float(rng.uniform(-spread, spread)))
        if all(math.hypot(p[0] - q[0], p[1] - q[1]) > clearance for q in positions):
            return p
    return None


# --- phone: a 33 MP photograph of ceiling LEDs blinking at 2–4 kHz ----------------

PHONE_SIZE = (7008, 4672)
PHONE_HFOV_DEG = 69.4  # a 26 mm-equivalent main camera
PHONE_ROW_TIME_US = 20.0


def _phone_frame(rng: np.random.Generator) -> FrameSpec:
    """A hand-held phone under a low ceiling (1–2 m), short exposure, full resolution.

    A phone's rolling shutter reads a row every ~20 µs, so LEDs at 2–4 kHz paint
    stripes 12–25 rows apart across a node some 300 rows high: many periods.
    """
    W, H = PHONE_SIZE
    focal = (W / 2) / math.tan(math.radians(PHONE_HFOV_DEG) / 2)
    height_m = float(rng.uniform(1.0, 2.0))
    radius_m = float(rng.uniform(0.03, 0.06))
    k = focal / height_m
    fw, fh = W / k, H / k
    n = int(rng.integers(3, 7))
    # Distinct frequencies 2–4 kHz, a geometric step apart.
    freqs = list(2000.0 * (2.0 ** (1.0 / max(n - 1, 1))) ** np.arange(n))
    rng.shuffle(freqs)
    positions: list[tuple[float, float]] = []
    for _ in range(500):
        if len(positions) == n:
            break
        p = (float(rng.uniform(-0.4, 0.4)) * fw, float(rng.uniform(-0.4, 0.4)) * fh)
        if all(math.hypot(p[0] - q[0], p[1] - q[1]) > 4.0 * radius_m for q in positions):
            positions.append(p)
    nodes, sources = [], []
    for i, (f, (nx, ny)) in enumerate(zip(freqs, positions, strict=False)):
        name = f"led-{i + 1}"
        mod = "sin" if rng.uniform() < 0.2 else "pwm"
        duty = 0.5 if mod == "sin" else float(rng.choice([0.3, 0.4, 0.5, 0.6, 0.7]))
        nodes.append(NodeLight(name, nx, ny, mod, float(round(f)), duty))
        wave = node_wave(mod, float(round(f)), duty, float(rng.uniform()), float(rng.uniform(0.85, 1.0)))
        sources.append(Source("node", name, nx, ny, "disk", (radius_m, radius_m), wave, float(rng.uniform(0.9, 1.1))))
    exposure_us = float(np.exp(rng.uniform(np.log(20.0), np.log(100.0))))
    camera = Camera(
        focal,
        (W - 1) / 2 + float(rng.normal(0, 10)),
        (H - 1) / 2 + float(rng.normal(0, 10)),
        PHONE_ROW_TIME_US,
        height_m,
        exposure_us,
    )
    level = float(rng.uniform(150.0, 400.0))
    optics = Optics(
        psf_sigma_px=float(rng.uniform(1.0, 2.0)),
        halo_fraction=float(rng.uniform(0.01, 0.05)),
        halo_sigma_rel=float(rng.uniform(0.2, 0.5)),
        bloom=0.2,
        read_noise_dn=float(rng.uniform(1.5, 3.0)),
        shot_noise_k=0.1,
        background_dn=float(rng.uniform(5.0, 25.0)),
        background_texture=0.15,
        vignetting=0.3,
        jpeg_quality=int(rng.integers(85, 96)),
    )
    pose = Pose(0.0, 0.0, float(rng.uniform(-math.pi, math.pi)))
    exposure = Exposure(W, H, camera, level, t0_s=float(rng.uniform(0, 1)))
    return FrameSpec(sources, nodes, pose, exposure, optics, {"preset": "phone", "nodes": n})


def sample_frame(preset: str, rng: np.random.Generator) -> FrameSpec:
    """One frame's scene, camera and optics drawn from ``preset``."""
    if preset == "thesis":
        return _thesis_frame(rng)
    if preset == "hard":
        return _hard_frame(rng)
    if preset == "phone":
        return _phone_frame(rng)
    raise ValueError(f"unknown preset {preset!r}; choose one of {', '.join(PRESETS)}")
