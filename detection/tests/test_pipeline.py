import json
import math
import subprocess
import sys
import textwrap
import time
from pathlib import Path

from detection import pipeline
from detection.camera import Pose, wrap_angle
from detection.pipeline import process_frame
from detection.tests import frames

NODES = [
    frames.NodeLight("A", -0.25, -0.15, "pwm", 2500.0, 0.5),
    frames.NodeLight("B", 0.20, -0.10, "pwm", 3500.0, 0.3),
    frames.NodeLight("C", 0.00, 0.20, "sin", 5000.0, 0.5),
]
POSE = Pose(0.03, -0.02, 0.4)
ROOT = Path(__file__).resolve().parents[2]


def rendered():
    cam = frames.camera(row_time_us=20.0, exposure_us=60.0)
    image, objects, _ = frames.render(
        [frames.node_source(n, radius_m=0.06) for n in NODES], pose=POSE, cam=cam, level=200.0
    )
    return image, cam, objects


def test_it_finds_fingerprints_identifies_and_locates_the_camera():
    image, cam, _ = rendered()
    result = process_frame(image, cam, NODES)
    assert sorted(d.node for d in result.detections) == ["A", "B", "C"]
    pose = result.pose.pose
    assert math.hypot(pose.x - POSE.x, pose.y - POSE.y) < 0.003
    assert abs(math.degrees(wrap_angle(pose.yaw - POSE.yaw))) < 0.5
    assert result.pose.residual_px < 1.0


def test_its_result_is_the_detect_json_contract():
    image, cam, _ = rendered()
    out = json.loads(json.dumps(process_frame(image, cam, NODES).to_dict("frame.png")))
    assert set(out) == {"image", "width", "height", "elapsed_ms", "detections", "pose"}
    assert (out["image"], out["width"], out["height"]) == ("frame.png", 640, 480)
    assert out["elapsed_ms"] > 0
    det = out["detections"][0]
    assert set(det) == {"bbox", "center", "radius", "score", "fingerprint", "node"}
    assert len(det["bbox"]) == 4 and len(det["center"]) == 2
    assert set(det["fingerprint"]) == {"modulation", "frequency_hz", "duty_cycle"}
    assert 0.0 <= det["fingerprint"]["duty_cycle"] <= 1.0
    assert set(out["pose"]) == {"x", "y", "yaw", "residual_px"}


def test_without_a_row_time_nodes_or_camera_it_says_less():
    image, cam, _ = rendered()
    bare = process_frame(image).to_dict()
    assert bare["pose"] is None and all(d["fingerprint"] is None and d["node"] is None for d in bare["detections"])
    no_nodes = process_frame(image, cam).to_dict()
    assert no_nodes["pose"] is None and all(d["node"] is None for d in no_nodes["detections"])
    assert all(d["fingerprint"] for d in no_nodes["detections"])


def test_boxes_are_clipped_to_the_frame():
    image, objects, _ = frames.render(
        [frames.node_source(NODES[0])], pose=Pose(NODES[0].x + 0.62, NODES[0].y, 0.0), level=500.0
    )
    (det,) = process_frame(image).to_dict()["detections"]
    x, y, w, h = det["bbox"]
    assert x == 0.0 and w > 0 and x + w <= 640 and y >= 0 and y + h <= 480
    assert det["center"][0] < 10


def test_the_thesis_detector_runs_the_same_pipeline():
    image, cam, _ = rendered()
    result = process_frame(image, cam, NODES, detector="cht")
    assert result.detector == "cht" and result.detections


def test_compiling_the_kernels_is_no_frames_time(monkeypatch):
    # A fresh process compiles (or loads) the numba kernels once, before the clock starts.
    calls = []
    pipeline.warm_up_kernels.cache_clear()
    monkeypatch.setattr(pipeline.kernels, "warm_up", lambda: (calls.append(1), time.sleep(0.3)))
    image, cam, _ = rendered()
    try:
        first = process_frame(image, cam, NODES)
        second = process_frame(image, cam, NODES)
    finally:
        pipeline.warm_up_kernels.cache_clear()  # the next test warms the real kernels
    assert calls == [1]  # once per process
    assert first.elapsed_ms < 250.0 and second.elapsed_ms < 250.0


def test_warming_up_leaves_no_kernel_for_a_frame_to_compile():
    # In a fresh process (another test may have compiled them already): after the
    # warm-up, the kernels the Python code calls itself find their compiled version,
    # on frames that take the reading's common paths, its halo's, and on hard frames.
    # With the kernels loaded from numba's on-disk cache, as a worker starts them: one
    # compiled afresh also registers the signatures of the kernels compiled into it, so
    # a process that compiles them passes whatever the warm-up leaves out. A first
    # process fills the cache.
    warm = "from detection import pipeline; pipeline.warm_up_kernels()"
    filled = subprocess.run([sys.executable, "-c", warm], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert filled.returncode == 0, filled.stderr
    script = textwrap.dedent(
        """
        import numpy as np
        from numba.core.registry import CPUDispatcher
        from detection import fingerprint_kernels, localise_kernels, pipeline
        from detection.detectors import circles, kernels
        from detection.evaluation import frame_inputs
        from detection.imageio import decode_image
        from detection.render.dataset import frame_record, frame_specs, render_spec
        from detection.render.frame import Optics
        from detection.tests import frames
        from detection.tests.test_pipeline import NODES, rendered
        pipeline.warm_up_kernels()
        modules = (kernels, fingerprint_kernels, localise_kernels)
        every = [v for m in modules for v in vars(m).values() if isinstance(v, CPUDispatcher)]
        before = [len(d.signatures) for d in every]
        circles.fit_circles(np.array([0.0, 4.0, 2.0]), np.array([2.0, 2.0, 0.0]), np.zeros(3, np.intp), 1)
        image, cam, _ = rendered()
        pipeline.process_frame(image, cam, NODES)
        # A node far over full scale, whose halo is read too: as a colour and a gray frame.
        halo = Optics(halo_fraction=0.08, halo_sigma_rel=0.7, jpeg_quality=None, background_dn=10.0)
        clipped, _, _ = frames.render([frames.node_source(NODES[1], radius_m=0.06)], cam=cam, level=1500.0, optics=halo)
        for frame in (clipped, clipped[:, :, 1].copy()):
            pipeline.process_frame(frame, cam, NODES)
        # And hard frames, decoded as a worker decodes them (one of these 50 takes a path
        # the frames above do not: a dip train's refit).
        for spec, rng in frame_specs("hard", 777001, 50):
            done = render_spec(spec, rng)
            camera, lights = frame_inputs(frame_record(spec, done, "frame" + done.extension))
            pipeline.process_frame(decode_image(done.encoded, "frame", gray=True), camera, lights)
        print([d.py_func.__name__ for d, n in zip(every, before) if len(d.signatures) != n])
        """
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"
