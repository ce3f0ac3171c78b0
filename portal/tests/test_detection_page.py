"""The Detection page (the thesis's node detection window), through Django's test client.

Every action is a plain form post (the page works before any script runs) that calls the
same service as the REST API; errors come back beside the field with the service's
message. Where a robot is needed, a real virtual robot answers on a free port.
"""

import re

import cv2
import numpy as np
import pytest
from django.core.files.uploadedfile import SimpleUploadedFile
from django.template.defaultfilters import floatformat
from django.test import Client
from django.urls import reverse

from detection.models import Capture, Robot
from portal.tests.detection_fixtures import *  # noqa: F403 - the fixtures
from simulator.robot.server import VirtualRobot
from vlp_site.trace.models import TraceEvent

pytestmark = pytest.mark.django_db


def page_url(slug="lab-a"):
    return reverse("portal:detection", kwargs={"slug": slug})


def fragment_url(name, slug="lab-a"):
    return reverse("portal:detection-fragment", kwargs={"slug": slug, "fragment": name})


def browser_for(user) -> Client:
    client = Client()
    client.force_login(user)
    return client


def post(client, action, htmx=False, **data):
    headers = {"HX-Request": "true"} if htmx else {}
    return client.post(page_url(), {"action": action, **data}, headers=headers)


def text_of(response) -> str:
    return re.sub(r"\s+", " ", response.content.decode())


def scene_png(scene, seed=5):
    """A frame of the virtual robot's scene as PNG, with the camera it was taken with."""
    data, _, camera = VirtualRobot(scene, seed=seed).frame(fmt="png")
    return data, camera


# --- what everyone sees, and what a viewer may not do


def test_a_viewer_sees_every_panel_with_the_controls_disabled_and_the_reason(users, testbed):
    response = browser_for(users["viewer"]).get(page_url())
    assert response.status_code == 200
    html = text_of(response)
    for heading in ("Latest capture", "Robot connection", "Fetch frames", "Camera settings", "Drive the robot"):
        assert heading in html
    assert "Upload a frame" in html and "Past captures" in html
    # Every panel's controls sit in a disabled fieldset that says why.
    assert html.count("<fieldset disabled") == 5
    assert "Only operators and managers of Lab A can do this; you are a viewer." in html
    assert "Only managers of Lab A can do this; you are a viewer." in html


def test_a_manager_has_every_control_enabled(users, testbed):
    html = text_of(browser_for(users["manager"]).get(page_url()))
    assert "<fieldset disabled" not in html and "can do this" not in html


@pytest.mark.parametrize(
    "action,data",
    [
        ("fetch", {}),
        ("periodic_start", {"period_s": 2}),
        ("periodic_stop", {}),
        ("camera", {"gain": 2}),
        ("drive", {"direction": "forward", "speed": 0.5, "duration_ms": 500}),
        ("robot", {"base_url": "http://127.0.0.1:8081"}),
    ],
)
def test_a_viewer_posting_anyway_is_refused(users, testbed, action, data):
    assert post(browser_for(users["viewer"]), action, **data).status_code == 403
    assert not Capture.objects.exists() and not Robot.objects.exists()


def test_an_operator_may_not_set_the_robot(users, testbed):
    assert post(browser_for(users["operator"]), "robot", base_url="http://127.0.0.1:8081").status_code == 403
    assert "Only managers of Lab A" in text_of(browser_for(users["operator"]).get(page_url()))


def test_a_non_member_gets_404_for_the_page_and_its_fragments(users, testbed):
    outsider = browser_for(users["outsider"])
    assert outsider.get(page_url()).status_code == 404
    assert outsider.get(fragment_url("latest")).status_code == 404
    assert post(outsider, "fetch").status_code == 404


def test_an_unknown_action_or_fragment_is_refused(users, testbed):
    operator = browser_for(users["operator"])
    assert post(operator, "explode").status_code == 400
    assert operator.get(fragment_url("nothing")).status_code == 404


# --- the robot's connection


def test_a_manager_sets_the_robot_address_and_the_page_says_whether_it_answers(users, testbed, robot_server):
    manager = browser_for(users["manager"])
    response = post(manager, "robot", base_url=robot_server.url, height_m="1.1")
    assert response.status_code == 302 and response["Location"].endswith("#panel-connection")
    robot = Robot.objects.get(testbed=testbed)
    assert robot.base_url == robot_server.url and robot.height_m == 1.1
    assert TraceEvent.objects.filter(kind="robot.configured", actor=users["manager"]).exists()
    page = text_of(manager.get(page_url()))
    assert f"Robot address set to {robot_server.url}." in page
    assert "not checked yet" in page  # a page render never waits for the robot
    # With script, the state is asked for once the page is loaded; without, ?check=1 asks.
    state = text_of(manager.get(fragment_url("robot")))
    assert "✔ answers" in state and "Camera at 640×480 px, exposure 60.0 µs, gain 2.0." in state
    assert 'hx-trigger="every 30s"' in state  # and asks again while the page is open
    assert "✔ answers" in text_of(manager.get(page_url() + "?check=1"))


def test_the_robot_state_fragment_fills_in_the_camera_form_with_the_robots_settings(users, robot):
    html = text_of(browser_for(users["operator"]).get(fragment_url("robot") + "?camera=1"))
    assert 'id="panel-camera"' in html and 'hx-swap-oob="true"' in html
    assert 'name="exposure_us" value="60.0"' in html and 'name="width" value="640"' in html


def test_a_robot_that_does_not_answer_is_shown_so_with_the_reason(users, testbed, settings):
    settings.ROBOT_ALLOWED_ORIGINS = ["http://127.0.0.1:9"]
    Robot.objects.create(testbed=testbed, base_url="http://127.0.0.1:9", height_m=1.2)
    html = text_of(browser_for(users["viewer"]).get(fragment_url("robot")))
    assert "✖ does not answer" in html and "no answer from the robot" in html


@pytest.mark.parametrize(
    "url,message",
    [
        ("http://127.0.0.1:5432", "is not an allowed robot address (ROBOT_ALLOWED_ORIGINS"),
        ("not a url", "Enter a valid URL."),
        ("ftp://127.0.0.1:8081", "it must be an http:// or https:// URL with a host"),
    ],
)
def test_a_bad_robot_address_is_refused_beside_the_field_and_kept(users, testbed, settings, url, message):
    settings.ROBOT_ALLOWED_ORIGINS = ["http://127.0.0.1:8081"]
    response = post(browser_for(users["manager"]), "robot", base_url=url, height_m="1.4")
    assert response.status_code == 400
    html = text_of(response)
    field = html[html.index('<label for="robot_base_url"') : html.index('<label for="robot_height_m"')]
    assert message in field
    assert f'value="{url}"' in field  # what was typed is not lost
    assert not Robot.objects.exists()


def test_with_htmx_a_form_answers_its_own_panel_errors_included(users, testbed, settings):
    settings.ROBOT_ALLOWED_ORIGINS = ["http://127.0.0.1:8081"]
    response = post(browser_for(users["manager"]), "robot", htmx=True, base_url="http://127.0.0.1:5432")
    html = text_of(response)
    assert response.status_code == 200 and html.startswith('<section class="card panel" id="panel-connection"')
    assert "ROBOT_ALLOWED_ORIGINS" in html and "<html" not in html


# --- fetching frames


@pytest.mark.django_db(transaction=True)  # the request commits: the eager worker runs inside it
def test_an_operator_fetches_a_frame_and_sees_the_nodes_and_the_pose(users, robot, eager_celery, media):
    operator = browser_for(users["operator"])
    response = post(operator, "fetch")
    assert response.status_code == 302
    capture = Capture.objects.get()
    assert capture.state == "done", capture.reason
    html = text_of(operator.get(page_url()))
    assert f"Capture #{capture.pk} done." in html
    annotated = f"/api/v1/testbeds/lab-a/captures/{capture.pk}/annotated/"
    assert f'<img src="{annotated}"' in html
    table = html[html.index('<table class="list nodes-found">') :]
    table = table[: table.index("</table>")]
    for detection in capture.result["detections"]:
        assert f"<td>{detection['node']}</td>" in table
        assert f"PWM {floatformat(detection['fingerprint']['frequency_hz'], 1)} Hz" in table
    assert sorted(d["node"] for d in capture.result["detections"]) == ["N1", "N2", "N3"]
    pose = capture.result["pose"]
    assert f"{floatformat(pose['x'], 3)} m" in html and f"{floatformat(pose['y'], 3)} m" in html and "heading" in html
    # The connection panel's line about the robot is redrawn after a capture: it fetched just now.
    meta = text_of(operator.get(fragment_url("robot-meta")))
    assert "Last frame fetched: none yet" not in meta and "Last frame fetched: 20" in meta
    # The image is served only by the API's sniffed-type view, to members.
    image = operator.get(annotated)
    assert image.status_code == 200 and image["Content-Type"] == "image/png"
    assert browser_for(users["outsider"]).get(annotated).status_code == 404


def test_fetching_without_a_robot_says_to_set_its_address_beside_the_button(users, testbed):
    response = post(browser_for(users["operator"]), "fetch")
    assert response.status_code == 400
    html = text_of(response)
    form = html[html.index('value="fetch"') : html.index("Fetch one frame")]
    assert "testbed lab-a has no robot; set its address first" in form


@pytest.mark.django_db(transaction=True)  # the request commits: the eager worker runs inside it
def test_a_fetch_from_a_robot_that_does_not_answer_fails_with_the_reason(users, testbed, settings, eager_celery, media):
    settings.ROBOT_ALLOWED_ORIGINS = ["http://127.0.0.1:9"]
    Robot.objects.create(testbed=testbed, base_url="http://127.0.0.1:9", height_m=1.2)
    response = post(browser_for(users["operator"]), "fetch")
    assert response.status_code == 400
    capture = Capture.objects.get()
    html = text_of(response)
    assert f"Capture #{capture.pk} failed: GET http://127.0.0.1:9/camera/frame: no answer from the robot" in html
    assert "✖ Failed" in html  # and the latest capture says so too


def test_a_robot_address_no_longer_allowed_is_not_contacted(users, testbed, settings):
    settings.ROBOT_ALLOWED_ORIGINS = ["http://127.0.0.1:8081"]
    Robot.objects.create(testbed=testbed, base_url="http://127.0.0.1:6379", height_m=1.2)
    response = post(browser_for(users["operator"]), "camera", gain="2")
    assert response.status_code == 400 and "not an allowed robot address" in text_of(response)


def test_periodic_fetching_starts_with_its_period_and_stops(users, robot, testbed):
    operator = browser_for(users["operator"])
    assert post(operator, "periodic_start", period_s="2.5").status_code == 302
    robot_row = Robot.objects.get()
    assert robot_row.fetch_period_s == 2.5
    html = text_of(operator.get(page_url()))
    assert "▶ on</span> every 2.5 s" in html and "Fetching a frame every 2.5 s." in html
    assert 'data-periodic="on"' in html
    assert post(operator, "periodic_stop").status_code == 302
    assert Robot.objects.get().fetch_period_s is None
    assert "■ off" in text_of(operator.get(page_url()))
    kinds = list(TraceEvent.objects.filter(kind__startswith="robot.periodic").values_list("kind", flat=True))
    assert sorted(kinds) == ["robot.periodic_started", "robot.periodic_stopped"]


def test_the_fetch_panel_fragment_says_whether_periodic_fetching_is_on(users, robot):
    operator = browser_for(users["operator"])
    assert 'data-periodic="off"' in text_of(operator.get(fragment_url("fetch")))
    post(operator, "periodic_start", period_s="3")
    panel = text_of(operator.get(fragment_url("fetch")))
    assert panel.startswith('<section class="card panel" id="panel-fetch"') and 'data-periodic="on"' in panel
    assert "every 3 s" in panel


def test_a_period_out_of_bounds_is_refused_beside_the_field(users, robot):
    response = post(browser_for(users["operator"]), "periodic_start", period_s="0.1")
    assert response.status_code == 400
    html = text_of(response)
    assert "Ensure this value is greater than or equal to 0.5." in html and 'value="0.1"' in html
    assert Robot.objects.get().fetch_period_s is None


def test_periodic_fetching_without_a_robot_says_so(users, testbed):
    operator = browser_for(users["operator"])
    assert "has no robot" in text_of(post(operator, "periodic_start", period_s="2"))
    assert "has no robot" in text_of(post(operator, "periodic_stop"))


# --- the camera and driving


def test_an_operator_changes_the_camera_settings_on_the_robot(users, robot):
    operator = browser_for(users["operator"])
    assert post(operator, "camera", exposure_us="200", gain="").status_code == 302
    assert robot.robot.settings.exposure_us == 200 and robot.robot.settings.gain == 2.0
    assert "Camera settings now in force: exposure_us 200, gain 2, width 640, height 480." in text_of(
        operator.get(page_url())
    )
    assert TraceEvent.objects.filter(kind="robot.camera").exists()


def test_the_robots_refusal_of_a_setting_is_shown_beside_the_camera_form(users, robot):
    response = post(browser_for(users["operator"]), "camera", width="800", height="600")
    assert response.status_code == 400
    html = text_of(response)
    assert "The robot did not answer as expected: PUT /camera/settings: HTTP 400 resolution 800x600" in html
    assert 'name="width" value="800"' in html
    assert robot.robot.settings.width == 640


def test_an_empty_camera_form_asks_for_a_setting(users, robot):
    assert "Fill in at least one setting to change." in text_of(post(browser_for(users["operator"]), "camera"))


def test_an_operator_drives_the_robot_at_the_speed_given(users, robot):
    before = robot.robot.pose
    response = post(browser_for(users["operator"]), "drive", direction="forward", speed="1", duration_ms="500")
    assert response.status_code == 302
    after = robot.robot.pose
    assert ((after.x - before.x) ** 2 + (after.y - before.y) ** 2) ** 0.5 == pytest.approx(0.25)
    event = TraceEvent.objects.get(kind="robot.drive")
    assert event.data == {"direction": "forward", "speed": 1.0, "duration_ms": 500}


def test_with_htmx_driving_answers_only_the_result_line(users, robot):
    response = post(browser_for(users["operator"]), "drive", htmx=True, direction="rotate_left", speed="0.5")
    html = text_of(response)
    assert response.status_code == 200 and "<section" not in html
    assert "Duration (ms): This field is required." in html
    before = robot.robot.pose
    response = post(
        browser_for(users["operator"]), "drive", htmx=True, direction="rotate_left", speed="0.5", duration_ms="200"
    )
    assert "Rotate left at 50% for 200 ms: the robot answered." in text_of(response)
    assert robot.robot.pose.yaw != before.yaw


def test_a_bad_drive_command_is_refused_and_the_robot_does_not_move(users, robot):
    before = robot.robot.pose
    operator = browser_for(users["operator"])
    response = post(operator, "drive", direction="forward", speed="2", duration_ms="500")
    assert response.status_code == 400 and "Ensure this value is less than or equal to 1.0." in text_of(response)
    response = post(operator, "drive", direction="up", speed="0.5", duration_ms="500")
    assert response.status_code == 400 and "Select a valid choice." in text_of(response)
    assert robot.robot.pose == before


def test_driving_a_robot_that_does_not_answer_says_so(users, testbed, settings):
    settings.ROBOT_ALLOWED_ORIGINS = ["http://127.0.0.1:9"]
    Robot.objects.create(testbed=testbed, base_url="http://127.0.0.1:9", height_m=1.2)
    response = post(browser_for(users["operator"]), "drive", direction="stop", speed="0", duration_ms="0")
    assert response.status_code == 400
    assert "The robot did not answer as expected: POST http://127.0.0.1:9/drive: no answer" in text_of(response)


# --- uploading a frame


@pytest.mark.django_db(transaction=True)  # the request commits: the eager worker runs inside it
def test_an_uploaded_frame_is_detected_and_shown(users, scene_testbed, eager_celery, media):
    data, camera = scene_png(scene_testbed)
    operator = browser_for(users["operator"])
    body = {
        "action": "upload",
        "frame": SimpleUploadedFile("ceiling.png", data, content_type="image/png"),
        "focal_px": camera.focal_px,
        "row_time_us": camera.row_time_us,
        "height_m": camera.height_m,
    }
    assert operator.post(page_url(), body).status_code == 302
    capture = Capture.objects.get()
    assert capture.state == "done" and capture.source == "upload"
    html = text_of(operator.get(page_url()))
    assert "<td>N1</td>" in html and "<td>N2</td>" in html and "<td>N3</td>" in html
    assert f"{floatformat(capture.result['pose']['x'], 3)} m" in html


@pytest.mark.django_db(transaction=True)  # the request commits: the eager worker runs inside it
def test_an_upload_without_the_camera_figures_shows_the_nodes_and_no_pose(users, scene_testbed, eager_celery, media):
    data, _ = scene_png(scene_testbed)
    operator = browser_for(users["operator"])
    operator.post(page_url(), {"action": "upload", "frame": SimpleUploadedFile("f.png", data)})
    html = text_of(operator.get(page_url()))
    assert Capture.objects.get().state == "done"
    assert "No pose: it needs" in html and "Nodes found (" in html


def test_a_file_that_is_no_image_is_refused_beside_the_frame_field(users, testbed, media):
    response = browser_for(users["operator"]).post(
        page_url(),
        {"action": "upload", "frame": SimpleUploadedFile("notes.png", b"\x89PNG not really"), "focal_px": "500"},
    )
    assert response.status_code == 400
    html = text_of(response)
    field = html[html.index('<label for="upload_frame"') : html.index('<label for="upload_detector"')]
    assert "notes.png" in field and 'class="errorlist' in field
    assert 'name="focal_px" value="500"' in html  # the rest of the form is kept
    assert not Capture.objects.exists()


def test_an_upload_with_no_file_asks_for_one(users, testbed):
    html = text_of(browser_for(users["operator"]).post(page_url(), {"action": "upload"}))
    assert "This field is required." in html


# --- live parts and the gallery


def test_the_latest_fragment_answers_204_while_nothing_changed(users, testbed, media):
    viewer = browser_for(users["viewer"])
    assert viewer.get(fragment_url("latest") + "?known=none").status_code == 204
    capture = Capture.objects.create(testbed=testbed, source="upload")
    response = viewer.get(fragment_url("latest") + "?known=none")
    assert response.status_code == 200 and f"#{capture.pk}" in text_of(response)
    assert 'data-pending="true"' in text_of(response) and "Waiting for the detector" in text_of(response)
    assert viewer.get(fragment_url("latest") + f"?known={capture.pk}-pending").status_code == 204


@pytest.mark.django_db(transaction=True)  # the request commits: the eager worker runs inside it
def test_an_action_that_made_a_capture_tells_the_page_to_refresh(users, scene_testbed, eager_celery, media):
    data, _ = scene_png(scene_testbed)
    response = browser_for(users["operator"]).post(
        page_url(), {"action": "upload", "frame": SimpleUploadedFile("f.png", data)}, headers={"HX-Request": "true"}
    )
    assert response.status_code == 200 and response["HX-Trigger"] == '{"vlp-captures": {}}'
    assert "<html" not in text_of(response) and 'id="panel-upload"' in text_of(response)


def test_the_gallery_is_paginated_with_lazy_thumbnails_from_the_safe_url(users, testbed, media):
    ok, encoded = cv2.imencode(".png", np.zeros((12, 16), np.uint8))
    captures = []
    for _ in range(14):
        capture = Capture(testbed=testbed, source="upload", state="failed", reason="test")
        capture.frame.save("upload.png", SimpleUploadedFile("x.png", encoded.tobytes()), save=False)
        capture.save()
        captures.append(capture)
    viewer = browser_for(users["viewer"])
    first = text_of(viewer.get(page_url()))
    gallery = first[first.index('id="panel-gallery"') :]
    assert "Page 1 of 2" in gallery and "(14)" in gallery
    assert gallery.count('loading="lazy"') == 12
    newest = captures[-1]
    assert f'src="/api/v1/testbeds/lab-a/captures/{newest.pk}/frame/" loading="lazy"' in gallery
    second = text_of(viewer.get(fragment_url("gallery") + "?page=2"))
    assert second.count('loading="lazy"') == 2 and f"#{captures[0].pk} " in second
    assert "hx-trigger" not in second.split(">")[0]  # a later page is not replaced by new captures
    # Picking a capture shows it in the image space, without live replacement.
    picked = text_of(viewer.get(page_url() + f"?capture={captures[0].pk}"))
    assert f"Capture #{captures[0].pk}</h2>" in picked and "Show the newest capture" in picked
