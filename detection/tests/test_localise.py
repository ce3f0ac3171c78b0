import itertools
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from detection.camera import Camera, Pose, project, wrap_angle
from detection.detectors.base import Detection
from detection.lights import NodeLight
from detection.localise import localise, rigid_fit
from detection.localise_kernels import pair_poses, reprojection_errors

CAM = Camera(focal_px=600.0, cx=320.0, cy=240.0, height_m=2.0)
NODES = [
    NodeLight("A", 0.0, 0.0, "pwm", 1000.0, 0.5),
    NodeLight("B", 0.8, 0.1, "pwm", 1300.0, 0.5),
    NodeLight("C", 0.3, 0.7, "pwm", 1700.0, 0.5),
    NodeLight("D", -0.4, 0.5, "pwm", 2200.0, 0.5),
]


def seen(pose: Pose, names: list[str], noise_px: float = 0.0, seed: int = 0) -> list[Detection]:
    rng = np.random.default_rng(seed)
    out = []
    for n in NODES:
        if n.name in names:
            u, v = project(CAM, pose, n.x, n.y)
            u, v = float(u) + rng.normal(0, noise_px), float(v) + rng.normal(0, noise_px)
            out.append(Detection(u, v, 15.0, 1.0, (u - 15, v - 15, 30, 30), node=n.name))
    return out


@settings(max_examples=40, deadline=None)
@given(st.floats(-1, 1), st.floats(-1, 1), st.floats(-math.pi, math.pi))
def test_two_identified_nodes_give_the_pose(x, y, yaw):
    pose = Pose(x, y, yaw)
    est = localise(seen(pose, ["A", "B"]), NODES, CAM)
    assert est is not None
    assert math.hypot(est.pose.x - x, est.pose.y - y) < 1e-6
    assert abs(wrap_angle(est.pose.yaw - yaw)) < 1e-6
    assert est.residual_px < 1e-6


def test_the_residual_reflects_pixel_noise():
    est = localise(seen(Pose(0.2, 0.3, 0.5), ["A", "B", "C", "D"], noise_px=0.5), NODES, CAM)
    assert 0.1 < est.residual_px < 1.5
    assert math.hypot(est.pose.x - 0.2, est.pose.y - 0.3) < 0.01


def test_one_wrong_match_among_four_is_voted_out():
    pose = Pose(0.1, 0.2, 1.0)
    dets = seen(pose, ["A", "B", "C", "D"])
    dets[3].node, dets[1].node = "B", None  # D's detection wrongly named B
    dets[1].node = None
    est = localise(dets, NODES, CAM, label_by_pose=False)
    assert est is not None and est.outliers == ["B"]
    assert math.hypot(est.pose.x - 0.1, est.pose.y - 0.2) < 1e-6
    assert dets[3].node is None and dets[3].extra["rejected_node"] == "B"


def test_two_nodes_that_disagree_give_no_pose():
    dets = seen(Pose(0.0, 0.0, 0.0), ["A", "B"])
    dets[1].cx += 60.0  # wrong match: the pair's length does not fit the ceiling
    assert localise(dets, NODES, CAM) is None


def test_it_names_an_unidentified_detection_from_the_pose():
    dets = seen(Pose(0.1, 0.1, 0.3), ["A", "B", "C"])
    dets[2].node = None
    est = localise(dets, NODES, CAM)
    assert est is not None and dets[2].node == "C" and dets[2].extra["identified_by"] == "pose"


def test_the_rigid_fit_is_the_inverse_of_the_camera_model():
    world = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 2.0]])
    yaw = 0.7
    rot = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
    offsets = (world - np.array([0.5, -0.2])) @ rot  # R(−yaw)·(P − t), row-wise
    pose = rigid_fit(offsets, world)
    assert np.allclose([pose.x, pose.y, pose.yaw], [0.5, -0.2, yaw])


def test_every_pair_s_pose_at_once_is_the_rigid_fit_of_that_pair():
    # The localisation scores all pairs in one pass; each must be the pair's own fit.
    rng = np.random.default_rng(4)
    offsets, world = rng.uniform(-1, 1, (5, 2)), rng.uniform(-1, 1, (5, 2))
    x, y, yaw = pair_poses(offsets, world)
    pixels = rng.uniform(0, 640, (5, 2))
    scale = CAM.focal_px / CAM.height_m
    for k, (i, j) in enumerate(itertools.combinations(range(5), 2)):
        pose = rigid_fit(offsets[[i, j]], world[[i, j]])
        assert np.allclose([x[k], y[k], yaw[k]], [pose.x, pose.y, pose.yaw])
        # The kernel's reprojection error is the camera model's (docs/camera-model.md).
        u, v = project(CAM, pose, world[:, 0], world[:, 1])
        errors = reprojection_errors(pose.x, pose.y, pose.yaw, world, pixels, CAM.cx, CAM.cy, scale)
        assert np.allclose(errors, np.hypot(u - pixels[:, 0], v - pixels[:, 1]))
