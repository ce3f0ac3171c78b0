"""A robot's address cannot make the server reach hosts and ports nobody allowed (SSRF)."""

import http.server
import threading

import pytest

from detection.models import Robot
from detection.robot_client import RobotClient, RobotError, robot_url_problem

ALLOWED = ["http://127.0.0.1:8081", "https://robot.lab.example"]


@pytest.mark.parametrize(
    "url",
    [
        "http://127.0.0.1:5432",  # PostgreSQL
        "http://127.0.0.1:6379/",  # Redis
        "http://localhost:8081",  # same port, another host name
        "ftp://127.0.0.1:8081",
        "file:///etc/passwd",
        "http://user:pw@127.0.0.1:8081",
        "http://127.0.0.1:8081/?x=1",
        "http://127.0.0.1:8081/#frag",
        "http://127.0.0.1:99999",
        "http://[::1]:8081",
        "https://robot.lab.example:8443",
    ],
)
def test_an_address_outside_the_allowed_origins_is_refused(url):
    assert robot_url_problem(url, ALLOWED)


@pytest.mark.parametrize("url", ["http://127.0.0.1:8081", "http://127.0.0.1:8081/robot/", "https://robot.lab.example/"])
def test_an_allowed_origin_with_any_path_is_accepted(url):
    assert robot_url_problem(url, ALLOWED) is None


def test_a_manager_cannot_point_the_robot_at_the_database(client_for, users, testbed, settings):
    settings.ROBOT_ALLOWED_ORIGINS = ALLOWED
    body = {"base_url": "http://127.0.0.1:5432", "height_m": 1.4}
    response = client_for(users["manager"]).put("/api/v1/testbeds/lab-a/robot/", body, format="json")
    assert response.status_code == 400 and "ROBOT_ALLOWED_ORIGINS" in response.json()["base_url"][0]
    assert not Robot.objects.exists()


def test_a_robot_stored_before_the_setting_changed_is_not_contacted(client_for, users, testbed, settings):
    settings.ROBOT_ALLOWED_ORIGINS = ALLOWED
    Robot.objects.create(testbed=testbed, base_url="http://127.0.0.1:6379", height_m=1.2)
    response = client_for(users["operator"]).get("/api/v1/testbeds/lab-a/robot/camera/")
    assert response.status_code == 502 and "not an allowed robot address" in response.json()["detail"]


def test_closed_and_silent_ports_answer_the_same_message():
    closed = RobotClient("http://127.0.0.1:9", timeout=0.5)
    with pytest.raises(RobotError) as refused:
        closed.get_settings()
    assert "no answer from the robot within 0.5 s" in str(refused.value)
    assert "refused" not in str(refused.value).lower()


def test_a_redirect_is_not_followed():
    class Redirect(http.server.BaseHTTPRequestHandler):
        def do_GET(self):
            self.send_response(302)
            self.send_header("Location", "http://127.0.0.1:5432/")
            self.end_headers()

        def log_message(self, *args):
            pass

    server = http.server.HTTPServer(("127.0.0.1", 0), Redirect)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        with pytest.raises(RobotError) as raised:
            RobotClient(f"http://127.0.0.1:{server.server_port}", timeout=2).get_settings()
        assert "HTTP 302" in str(raised.value)
    finally:
        server.shutdown()
