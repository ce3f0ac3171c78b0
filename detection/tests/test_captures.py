"""Captures through the platform: upload or robot fetch → Celery task → result, annotated frame, trace."""

import math

import cv2
import numpy as np
import pytest

from detection.models import Capture, Robot
from detection.tests.fixtures import *  # noqa: F403 - the fixtures (eager_celery, media, scene_testbed)
from simulator.robot.server import VirtualRobot, start_robot_server
from vlp_site.trace.models import TraceEvent


@pytest.fixture
def robot(testbed, scene_testbed, settings):
    server, _ = start_robot_server(scene_testbed, seed=3)
    settings.ROBOT_ALLOWED_ORIGINS = [server.url]
    # A short exposure, so every node's stripes are resolved (500 µs washes out 2 kHz).
    server.robot.update_settings({"exposure_us": 60})
    Robot.objects.create(testbed=testbed, base_url=server.url, height_m=scene_testbed.height_m)
    yield server
    server.shutdown()


def post_robot_capture(client):
    return client.post("/api/v1/testbeds/lab-a/captures/", {"source": "robot"}, format="json")


def test_a_capture_fetched_from_the_robot_names_the_nodes_and_locates_the_robot(
    client_for, users, robot, eager_celery, media, django_capture_on_commit_callbacks
):
    with django_capture_on_commit_callbacks(execute=True):
        response = post_robot_capture(client_for(users["operator"]))
    assert response.status_code == 202, response.content
    capture = Capture.objects.get()
    assert capture.state == "done", capture.reason
    names = sorted(d["node"] for d in capture.result["detections"] if d["node"])
    assert names == ["N1", "N2", "N3"]
    truth = robot.robot.pose
    pose = capture.result["pose"]
    assert math.hypot(pose["x"] - truth.x, pose["y"] - truth.y) < 0.03
    assert capture.camera["row_time_us"] > 0 and capture.camera["height_m"] == pytest.approx(1.1)
    event = TraceEvent.objects.get(kind="capture.done")
    assert "N1" in event.message and "robot at" in event.message


def test_the_annotated_frame_is_served_to_members_only(
    client_for, users, robot, eager_celery, media, django_capture_on_commit_callbacks
):
    with django_capture_on_commit_callbacks(execute=True):
        post_robot_capture(client_for(users["operator"]))
    capture = Capture.objects.get()
    detail = client_for(users["viewer"]).get(f"/api/v1/testbeds/lab-a/captures/{capture.pk}/").json()
    assert detail["annotated_url"].endswith(f"/captures/{capture.pk}/annotated/")
    response = client_for(users["viewer"]).get(f"/api/v1/testbeds/lab-a/captures/{capture.pk}/annotated/")
    image = cv2.imdecode(np.frombuffer(response.content, np.uint8), cv2.IMREAD_COLOR)
    assert image.shape[:2] == (detail["result"]["height"], detail["result"]["width"])
    assert (
        client_for(users["outsider"]).get(f"/api/v1/testbeds/lab-a/captures/{capture.pk}/annotated/").status_code == 404
    )


def test_an_uploaded_frame_is_detected_with_the_camera_figures_given(
    client_for, users, scene_testbed, eager_celery, media, django_capture_on_commit_callbacks
):
    robot = VirtualRobot(scene_testbed, seed=5)
    data, _, camera = robot.frame(fmt="png")
    from django.core.files.uploadedfile import SimpleUploadedFile

    body = {
        "frame": SimpleUploadedFile("frame.png", data, content_type="image/png"),
        "focal_px": camera.focal_px,
        "row_time_us": camera.row_time_us,
        "height_m": camera.height_m,
    }
    with django_capture_on_commit_callbacks(execute=True):
        response = client_for(users["operator"]).post("/api/v1/testbeds/lab-a/captures/", body, format="multipart")
    assert response.status_code == 202, response.content
    capture = Capture.objects.get()
    assert capture.state == "done" and len(capture.result["detections"]) == 3 and capture.result["pose"]


def test_the_readout_axis_of_an_upload_is_kept_and_a_bad_one_refused_beside_its_field(
    client_for, users, scene_testbed, eager_celery, media, django_capture_on_commit_callbacks
):
    from django.core.files.uploadedfile import SimpleUploadedFile

    robot = VirtualRobot(scene_testbed, seed=5)
    data, _, camera = robot.frame(fmt="png")
    body = {"frame": SimpleUploadedFile("frame.png", data, content_type="image/png"), "readout_axis": "diagonal"}
    response = client_for(users["operator"]).post("/api/v1/testbeds/lab-a/captures/", body, format="multipart")
    assert response.status_code == 400 and "readout_axis" in response.json()
    assert not Capture.objects.exists()
    body = {
        "frame": SimpleUploadedFile("frame.png", data, content_type="image/png"),
        "focal_px": camera.focal_px,
        "row_time_us": camera.row_time_us,
        "height_m": camera.height_m,
        "readout_axis": "y",
    }
    with django_capture_on_commit_callbacks(execute=True):
        response = client_for(users["operator"]).post("/api/v1/testbeds/lab-a/captures/", body, format="multipart")
    assert response.status_code == 202, response.content
    capture = Capture.objects.get()
    assert capture.camera["readout_axis"] == "y" and capture.state == "done" and capture.result["pose"]


def test_a_file_that_is_no_image_is_refused_with_a_field_error(client_for, users, testbed, media):
    from django.core.files.uploadedfile import SimpleUploadedFile

    body = {"frame": SimpleUploadedFile("frame.png", b"\x89PNG not really", content_type="image/png")}
    response = client_for(users["operator"]).post("/api/v1/testbeds/lab-a/captures/", body, format="multipart")
    assert response.status_code == 400 and "frame" in response.json()
    assert not Capture.objects.exists()


def test_an_unreachable_robot_fails_the_capture_with_a_reason(
    client_for, users, testbed, eager_celery, media, django_capture_on_commit_callbacks, settings
):
    settings.ROBOT_ALLOWED_ORIGINS = ["http://127.0.0.1:9"]
    Robot.objects.create(testbed=testbed, base_url="http://127.0.0.1:9", height_m=1.2)
    with django_capture_on_commit_callbacks(execute=True):
        post_robot_capture(client_for(users["operator"]))
    capture = Capture.objects.get()
    assert capture.state == "failed" and capture.reason
    assert Robot.objects.get().last_error == capture.reason
    assert TraceEvent.objects.filter(kind="capture.failed", level="warning").exists()


def test_a_robot_capture_without_a_robot_is_a_field_error(client_for, users, testbed):
    response = post_robot_capture(client_for(users["operator"]))
    assert response.status_code == 400 and "source" in response.json()


def test_a_viewer_reads_captures_but_cannot_take_one(client_for, users, testbed):
    assert client_for(users["viewer"]).get("/api/v1/testbeds/lab-a/captures/").status_code == 200
    assert post_robot_capture(client_for(users["viewer"])).status_code == 403
    assert client_for(users["outsider"]).get("/api/v1/testbeds/lab-a/captures/").status_code == 404


def test_running_a_capture_twice_changes_nothing_the_second_time(
    client_for, users, robot, eager_celery, media, django_capture_on_commit_callbacks
):
    from detection.services import run_capture

    with django_capture_on_commit_callbacks(execute=True):
        post_robot_capture(client_for(users["operator"]))
    capture = Capture.objects.get()
    run_capture(capture.pk)
    assert TraceEvent.objects.filter(kind="capture.done").count() == 1


def test_the_robot_is_driven_and_its_camera_set_through_the_platform(client_for, users, robot):
    client = client_for(users["operator"])
    before = robot.robot.pose
    response = client.post(
        "/api/v1/testbeds/lab-a/robot/drive/", {"direction": "forward", "speed": 1.0, "duration_ms": 500}, format="json"
    )
    assert response.status_code == 200, response.content
    assert robot.robot.pose != before
    assert client.put("/api/v1/testbeds/lab-a/robot/camera/", {"exposure_us": 200}, format="json").status_code == 200
    assert client.get("/api/v1/testbeds/lab-a/robot/camera/").json()["exposure_us"] == 200
    assert client.post("/api/v1/testbeds/lab-a/robot/drive/", {"direction": "up"}, format="json").status_code == 400
    assert (
        client_for(users["viewer"])
        .post("/api/v1/testbeds/lab-a/robot/drive/", {"direction": "stop"}, format="json")
        .status_code
        == 403
    )


def test_periodic_fetching_starts_runs_and_stops(users, robot, testbed, media, client_for):
    from detection.services import periodic_tick

    client = client_for(users["operator"])
    started = client.post("/api/v1/testbeds/lab-a/robot/periodic/", {"period_s": 2}, format="json").json()
    assert started["fetch_period_s"] == 2
    generation = Robot.objects.get().fetch_generation
    assert periodic_tick(Robot.objects.get().pk, generation) == 2
    assert Capture.objects.filter(state="done").count() == 1
    client.delete("/api/v1/testbeds/lab-a/robot/periodic/")
    assert periodic_tick(Robot.objects.get().pk, generation) is None  # the old chain ends
    assert Capture.objects.count() == 1
    assert client.post("/api/v1/testbeds/lab-a/robot/periodic/", {"period_s": 0.1}, format="json").status_code == 400


def test_a_manager_sets_the_robot_and_an_operator_may_not(client_for, users, testbed):
    body = {"base_url": "http://127.0.0.1:8081", "height_m": 1.4}
    assert client_for(users["operator"]).put("/api/v1/testbeds/lab-a/robot/", body, format="json").status_code == 403
    assert client_for(users["manager"]).put("/api/v1/testbeds/lab-a/robot/", body, format="json").status_code == 200
    assert client_for(users["viewer"]).get("/api/v1/testbeds/lab-a/robot/").json()["height_m"] == 1.4


def test_a_new_capture_and_a_periodic_start_enqueue_their_tasks_once_committed(
    testbed, users, monkeypatch, django_capture_on_commit_callbacks, settings
):
    # The services send detection.signals; the app's receivers enqueue the tasks.
    from detection import services, tasks

    settings.ROBOT_ALLOWED_ORIGINS = ["http://127.0.0.1:9"]
    sent = []
    monkeypatch.setattr(tasks.run_capture_task, "delay", lambda *args: sent.append(("capture", *args)))
    monkeypatch.setattr(tasks.periodic_fetch_task, "delay", lambda *args: sent.append(("periodic", *args)))
    robot = Robot.objects.create(testbed=testbed, base_url="http://127.0.0.1:9", height_m=2.5)
    with django_capture_on_commit_callbacks(execute=False) as callbacks:
        capture = services.create_robot_capture(testbed=testbed, user=users["operator"])
        robot = services.start_periodic(robot, 5, user=users["manager"])
    assert sent == []  # nothing before the commit
    for callback in callbacks:
        callback()
    assert sent == [("capture", capture.pk), ("periodic", robot.pk, robot.fetch_generation)]
