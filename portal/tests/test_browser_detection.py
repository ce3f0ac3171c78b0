"""The Detection page in a real Chromium against the WSGI live server and a real virtual robot.

The capture task runs eagerly inside the request (no worker here); the page learns of the
new capture from the action's answer (htmx), as it would from the trace with a live link.
"""

import math
import re

import pytest
from django.template.defaultfilters import floatformat
from playwright.sync_api import expect

from detection.models import Capture
from portal.tests.detection_fixtures import *  # noqa: F403 - the fixtures
from simulator.robot.server import VirtualRobot

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True)]

WAIT_MS = 15_000


@pytest.fixture
def site(settings, live_server):
    settings.ALLOWED_HOSTS = ["localhost", "127.0.0.1"]
    return live_server


def open_page(page, site, username):
    page.goto(f"{site.url}/accounts/login/?next=/testbeds/lab-a/detection/")
    page.fill("input[name=username]", username)
    page.fill("input[name=password]", f"pw-{username}")
    page.click("button[type=submit]")
    page.wait_for_url(f"{site.url}/testbeds/lab-a/detection/")


def test_an_operator_fetches_a_frame_and_sees_the_annotated_frame_and_the_nodes(
    site, users, robot, eager_celery, media, page
):
    open_page(page, site, "operator")
    # Once loaded, the page asks whether the robot answers and fills in the camera form from it.
    expect(page.locator("#robot-state")).to_contain_text("answers", timeout=WAIT_MS)
    expect(page.locator("#camera_width")).to_have_value("640", timeout=WAIT_MS)
    page.get_by_role("button", name="Fetch one frame").click()
    expect(page.locator("#panel-fetch .note")).to_contain_text("done", timeout=WAIT_MS)
    capture = Capture.objects.get()
    table = page.locator("#panel-latest table.nodes-found")
    expect(table).to_contain_text("N1", timeout=WAIT_MS)
    for name in ("N1", "N2", "N3"):
        expect(table.locator("td", has_text=name)).to_have_count(1)
    image = page.locator("#panel-latest figure img")
    expect(image).to_have_attribute("src", f"/api/v1/testbeds/lab-a/captures/{capture.pk}/annotated/")
    page.wait_for_function(
        "() => { const i = document.querySelector('#panel-latest figure img'); "
        "return i && i.complete && i.naturalWidth === 640; }",
        timeout=WAIT_MS,
    )
    pose = capture.result["pose"]
    expect(page.locator("#panel-latest .pose")).to_contain_text(f"{floatformat(pose['x'], 3)} m")
    # The gallery shows it too, its thumbnail loaded lazily from the same safe URL.
    expect(page.locator("#panel-gallery img[loading=lazy]")).to_have_count(1, timeout=WAIT_MS)


def test_the_arrow_keys_drive_the_robot_at_the_speed_shown(site, users, robot, page):
    open_page(page, site, "operator")
    start = robot.robot.pose
    page.locator("#drive-form").focus()
    page.keyboard.press("ArrowUp")
    result = page.locator("#drive-result")
    expect(result).to_contain_text("Forward at 50% for 500 ms: the robot answered.", timeout=WAIT_MS)
    moved = robot.robot.pose
    assert math.hypot(moved.x - start.x, moved.y - start.y) == pytest.approx(0.5 * 0.5 * 0.5)
    # Faster: + twice is 60 % of full speed, shown beside the slider; → moves right at it.
    page.keyboard.press("+")
    page.keyboard.press("+")
    expect(page.locator("#drive-speed-value")).to_have_text("60 % of full speed")
    page.keyboard.press("ArrowRight")
    expect(result).to_contain_text("Right at 60% for 500 ms", timeout=WAIT_MS)
    now = robot.robot.pose
    assert math.hypot(now.x - moved.x, now.y - moved.y) == pytest.approx(0.5 * 0.6 * 0.5)
    # A button drives too, without reloading the page (the focus stays in the panel).
    page.get_by_role("button", name="↻ Rotate right").click()
    expect(result).to_contain_text("Rotate right at 60%", timeout=WAIT_MS)
    assert robot.robot.pose.yaw != now.yaw


def test_a_viewers_controls_are_disabled_with_the_reason(site, users, robot, page):
    open_page(page, site, "viewer")
    reason = "Only operators and managers of Lab A can do this; you are a viewer."
    for name in ("Fetch one frame", "Start periodic fetching", "Apply the camera settings", "Upload and detect"):
        button = page.get_by_role("button", name=name)
        expect(button).to_be_disabled()
        expect(button).to_have_attribute("title", reason)
    expect(page.get_by_role("button", name="Save the robot")).to_have_attribute(
        "title", "Only managers of Lab A can do this; you are a viewer."
    )
    expect(page.locator("#panel-drive .reason")).to_have_text(reason)
    # Everything is still visible, and the arrow keys drive nothing.
    expect(page.locator("#robot-state")).to_contain_text("answers", timeout=WAIT_MS)
    start = robot.robot.pose
    page.locator("#drive-form").focus()
    page.keyboard.press("ArrowUp")
    expect(page.locator("#drive-result")).not_to_contain_text("the robot answered")
    assert robot.robot.pose == start


def test_an_uploaded_png_is_detected_and_shown(site, users, scene_testbed, eager_celery, media, tmp_path, page):
    data, _, camera = VirtualRobot(scene_testbed, seed=7).frame(fmt="png")
    path = tmp_path / "ceiling.png"
    path.write_bytes(data)
    open_page(page, site, "operator")
    page.set_input_files("#upload_frame", str(path))
    page.locator("#panel-upload summary").click()
    page.fill("#upload_focal_px", f"{camera.focal_px}")
    page.fill("#upload_height_m", f"{camera.height_m}")
    page.fill("#upload_row_time_us", f"{camera.row_time_us}")
    page.get_by_role("button", name="Upload and detect").click()
    expect(page.locator("#panel-upload .note")).to_contain_text("done", timeout=WAIT_MS)
    table = page.locator("#panel-latest table.nodes-found")
    expect(table).to_contain_text("N3", timeout=WAIT_MS)
    expect(page.locator("#panel-latest .pose")).to_contain_text("heading")
    assert Capture.objects.get().source == "upload"
    # A file that is no image: the message beside the field, nothing kept.
    bad = tmp_path / "notes.png"
    bad.write_bytes(b"\x89PNG not really")
    page.set_input_files("#upload_frame", str(bad))
    page.get_by_role("button", name="Upload and detect").click()
    expect(page.locator("#panel-upload .errorlist")).to_contain_text("notes.png", timeout=WAIT_MS)
    assert Capture.objects.count() == 1


def test_a_capture_made_elsewhere_appears_by_the_trace_or_by_polling_while_one_is_pending(
    site, users, testbed, media, page
):
    # A worker's captures (say, of periodic fetching): the page learns of them without a reload.
    pending = Capture.objects.create(testbed=testbed, source="robot")
    open_page(page, site, "viewer")
    latest = page.locator("#panel-latest")
    expect(latest).to_contain_text("Waiting for the detector", timeout=WAIT_MS)
    # No live link on this WSGI server: while a capture is pending the panel asks every few seconds.
    Capture.objects.filter(pk=pending.pk).update(state="failed", reason="the robot's frame is neither a PNG nor a JPEG")
    expect(latest).to_contain_text("Failed: the robot's frame is neither a PNG nor a JPEG", timeout=WAIT_MS)
    # Nothing pending now, so no more asking; a trace event (as live.js re-sends it) brings the next one.
    later = Capture.objects.create(testbed=testbed, source="upload", state="failed", reason="a later one")
    event = "{detail: {kind: 'capture.failed', data: {capture: id}}}"
    page.evaluate(f"id => document.dispatchEvent(new CustomEvent('vlp:trace', {event}))", later.pk)
    expect(latest).to_contain_text(f"#{later.pk}", timeout=WAIT_MS)
    expect(page.locator("#panel-gallery")).to_contain_text("(2)", timeout=WAIT_MS)


# --- with the real platform: a real Celery worker runs the capture, the trace socket brings it


@pytest.fixture(scope="module")
def platform_with_robot():
    from configs.tests.conftest import require_integration_services
    from simulator.harness import Platform
    from simulator.robot.scene import default_scene
    from simulator.robot.server import start_robot_server

    require_integration_services()
    server, thread = start_robot_server(default_scene(), seed=4)
    server.robot.update_settings({"exposure_us": 60})
    running = Platform(
        [{"slug": "it-robot", "nodes": 0, "eui_prefix": "70b3d57ee0"}], env={"ROBOT_ALLOWED_ORIGINS": server.url}
    )
    try:
        running.start()
        yield running, server
    finally:
        running.stop()
        server.shutdown()
        server.server_close()
        thread.join(timeout=5)


@pytest.mark.integration
def test_on_the_real_platform_a_fetched_frame_arrives_through_the_live_trace(platform_with_robot, page):
    platform, robot_server = platform_with_robot
    page.goto(f"{platform.origin}/accounts/login/?next=/testbeds/it-robot/detection/")
    page.fill("input[name=username]", "operator")  # the harness's user, a manager of its testbeds
    page.fill("input[name=password]", "it-operator")
    page.click("button[type=submit]")
    page.wait_for_url(f"{platform.origin}/testbeds/it-robot/detection/")
    page.wait_for_function("() => window.vlpDetection && window.vlpDetection.connected", timeout=WAIT_MS)
    page.fill("#robot_base_url", robot_server.url)
    page.fill("#robot_height_m", "1.1")
    page.get_by_role("button", name="Save the robot").click()
    expect(page.locator("#panel-connection .note")).to_contain_text("Robot address set", timeout=WAIT_MS)
    expect(page.locator("#robot-state")).to_contain_text("answers", timeout=WAIT_MS)
    page.get_by_role("button", name="Fetch one frame").click()
    # The worker runs it after the answer: the page hears of it from the trace, not by asking.
    expect(page.locator("#panel-fetch .note")).to_contain_text("queued", timeout=WAIT_MS)
    assert page.evaluate("() => window.vlpDetection.shouldPoll()") is False
    latest = page.locator("#panel-latest")
    expect(latest).to_contain_text("✔ Done", timeout=30_000)
    # No node of this testbed is lit, so the three lights are found but not named.
    expect(latest.locator("table.nodes-found")).to_contain_text("not identified")
    expect(latest.locator("figure img")).to_have_attribute("src", re.compile(r"/captures/\d+/annotated/$"))
