"""The robot client against the virtual robot, over real HTTP on 127.0.0.1."""

import math
import socket

import pytest

from detection.camera import wrap_angle
from detection.pipeline import process_frame
from detection.robot_client import RobotClient, RobotError
from simulator.robot import default_scene, start_robot_server


@pytest.fixture
def robot():
    server, thread = start_robot_server(seed=1)
    yield RobotClient(server.url, timeout=5.0)
    server.shutdown()
    server.server_close()
    thread.join(timeout=5)


def test_it_fetches_a_frame_with_its_camera_headers(robot):
    frame = robot.fetch_frame()
    assert frame.content_type == "image/jpeg"
    assert frame.row_time_us > 0 and frame.exposure_us == 100.0 and frame.focal_px > 0
    assert frame.image().shape == (480, 640)  # its gray levels, for the pipeline


def test_it_reads_and_changes_the_camera_settings(robot):
    assert robot.get_settings() == {"exposure_us": 100.0, "gain": 2.0, "width": 640, "height": 480}
    robot.put_settings(exposure_us=120, width=1280, height=720)
    frame = robot.fetch_frame()
    assert frame.exposure_us == 120.0 and frame.image().shape[:2] == (720, 1280)


def test_the_robot_refuses_bad_settings_with_its_reason(robot):
    with pytest.raises(RobotError, match="HTTP 400 resolution 100x100 is not supported"):
        robot.put_settings(width=100, height=100)
    with pytest.raises(RobotError, match="unknown camera setting 'iso'"):
        robot.put_settings(iso=100)


def test_driving_moves_the_robot(robot):
    start = robot.get_pose()
    robot.drive("forward", speed=1.0, duration_ms=400)  # 0.5 m/s for 0.4 s
    moved = robot.get_pose()
    assert math.hypot(moved.x - start.x, moved.y - start.y) == pytest.approx(0.2)
    robot.drive("rotate_left", speed=0.5, duration_ms=1000)
    assert wrap_angle(robot.get_pose().yaw - moved.yaw) == pytest.approx(-math.radians(45))
    with pytest.raises(RobotError, match="direction must be one of"):
        robot.drive("up")
    with pytest.raises(RobotError, match="speed must be a number 0–1"):
        robot.drive("forward", speed=2)


def test_frames_of_the_virtual_robot_locate_it(robot):
    robot.put_settings(exposure_us=60)
    frame = robot.fetch_frame()
    scene = default_scene()
    result = process_frame(frame.image(), frame.camera(scene.height_m), scene.nodes)
    assert sorted(d.node for d in result.detections if d.node) == ["N1", "N2", "N3"]
    truth = robot.get_pose()
    assert math.hypot(result.pose.pose.x - truth.x, result.pose.pose.y - truth.y) < 0.01


def test_an_unreachable_robot_is_a_clear_error():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # closed again when the block ends: nobody listens
    with pytest.raises(RobotError, match="no answer from the robot within 1.0 s"):
        RobotClient(f"http://127.0.0.1:{port}", timeout=1.0).get_pose()


def test_a_robot_that_never_answers_times_out():
    with socket.socket() as listener:
        listener.bind(("127.0.0.1", 0))
        listener.listen(1)  # accepts the connection, never answers
        port = listener.getsockname()[1]
        # The same words as for a closed port: an error does not tell what listens where.
        with pytest.raises(RobotError, match="no answer from the robot within 0.3 s"):
            RobotClient(f"http://127.0.0.1:{port}", timeout=0.3).fetch_frame()


def test_an_answer_that_breaks_the_protocol_is_a_clear_error(robot, monkeypatch):
    monkeypatch.setattr(RobotClient, "_request", lambda self, *a, **k: (b"<html>", {"Content-Type": "text/html"}))
    with pytest.raises(RobotError, match="expected a PNG or JPEG"):
        robot.fetch_frame()
    with pytest.raises(RobotError, match="not JSON"):
        robot.get_settings()


def test_the_frame_says_along_which_axis_its_sensor_rows_run(robot, monkeypatch):
    real = RobotClient._request

    def with_axis(value):
        def request(self, *args, **kwargs):
            body, headers = real(self, *args, **kwargs)
            return body, {**headers, "X-Readout-Axis": value}

        return request

    assert robot.fetch_frame().camera().readout_axis == "y"  # no header: rows
    monkeypatch.setattr(RobotClient, "_request", with_axis("x"))
    assert robot.fetch_frame().camera().readout_axis == "x"
    monkeypatch.setattr(RobotClient, "_request", with_axis("diagonal"))
    with pytest.raises(RobotError, match="X-Readout-Axis must be y or x"):
        robot.fetch_frame()
