import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from detection.camera import Camera, Pose, project, unproject, wrap_angle

CAM = Camera(focal_px=500.0, cx=320.0, cy=240.0, height_m=2.0)


def test_the_point_above_the_camera_lands_on_the_principal_point():
    u, v = project(CAM, Pose(1.0, 2.0, 0.7), 1.0, 2.0)
    assert (float(u), float(v)) == (320.0, 240.0)


def test_it_follows_the_design_formula_for_a_rotated_camera():
    # yaw 90°: a point 0.1 m further along +Y is straight ahead in +u.
    u, v = project(CAM, Pose(0.0, 0.0, math.pi / 2), 0.0, 0.1)
    assert math.isclose(float(u), 320.0 + 500.0 * 0.1 / 2.0, abs_tol=1e-9)
    assert math.isclose(float(v), 240.0, abs_tol=1e-9)


@settings(max_examples=60, deadline=None)
@given(
    st.floats(-5, 5),
    st.floats(-5, 5),
    st.floats(-math.pi, math.pi),
    st.floats(-3, 3),
    st.floats(-3, 3),
)
def test_unprojecting_a_projected_point_gives_it_back(x, y, yaw, X, Y):
    pose = Pose(x, y, yaw)
    u, v = project(CAM, pose, X, Y)
    back = unproject(CAM, pose, u, v)
    assert np.allclose(back, [X, Y], atol=1e-9)


def test_it_defaults_the_principal_point_to_the_frame_centre():
    cam = Camera(focal_px=400.0, height_m=1.0).resolved(641, 481)
    assert (cam.cx, cam.cy) == (320.0, 240.0)
    assert cam.can_localise


def test_wrapped_angles_stay_in_one_turn():
    assert math.isclose(wrap_angle(3 * math.pi), -math.pi)
    assert math.isclose(wrap_angle(-0.5), -0.5)


def test_the_readout_axis_defaults_to_the_rows_and_is_checked():
    assert Camera().readout_axis == "y"
    assert Camera(readout_axis=None).readout_axis == "y"  # a camera stored before the field
    assert Camera(readout_axis="x").to_dict()["readout_axis"] == "x"
    with pytest.raises(ValueError, match="readout_axis"):
        Camera(readout_axis="columns")
