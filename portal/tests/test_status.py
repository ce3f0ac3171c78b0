"""The status lights of every page: broker, network server, robot — who sees what, and how fast."""

import http.server
import json
import socket
import threading
import time

import pytest
from django.test import Client
from django.urls import reverse

from detection import limits as detection_limits
from detection import services as detection_services
from detection.models import Robot
from nodes.network_servers import NotConfigured
from vlp_site.mqtt import status


@pytest.fixture(autouse=True)
def shared_cache(settings):
    """A private shared cache: the listeners' heartbeats of other runs are not ours."""
    settings.CACHES = {
        **settings.CACHES,
        "shared": {"BACKEND": "django.core.cache.backends.locmem.LocMemCache", "LOCATION": "portal-status-tests"},
    }
    yield
    from django.core.cache import caches

    caches["shared"].clear()


def browser(user):
    client = Client()
    client.force_login(user)
    return client


def light(html: str, key: str) -> str:
    """The state word of one light in a page (its ``data-state``)."""
    marker = f'data-light="{key}" data-state="'
    assert marker in html, f"no {key} light in the page"
    return html.split(marker, 1)[1].split('"', 1)[0]


def overview(user, testbed) -> str:
    return browser(user).get(reverse("portal:overview", kwargs={"slug": testbed.slug})).content.decode()


@pytest.mark.django_db
def test_every_testbed_page_shows_the_broker_network_server_and_robot(users, testbed):
    status.record("listener-1", state="connected", since=time.time() - 60)
    for page in ("overview", "mqtt", "trace"):
        html = browser(users["viewer"]).get(reverse(f"portal:{page}", kwargs={"slug": testbed.slug})).content.decode()
        assert light(html, "broker") == "connected"
        assert light(html, "network-server") == "listening"
        assert light(html, "robot") == "none set"
        # A word and a shape beside the colour, the details one click away.
        assert "Broker: connected" in html and "●" in html and "<details" in html


@pytest.mark.django_db
def test_a_lost_broker_is_red_with_a_word_and_the_network_server_unreachable(users, testbed):
    status.record("listener-1", state="disconnected", since=time.time() - 5, detail="connection refused")
    html = overview(users["viewer"], testbed)
    assert light(html, "broker") == "disconnected"
    assert "Broker: disconnected" in html and "▲" in html and "light-bad" in html
    assert light(html, "network-server") == "unreachable"
    assert "connection refused" in html  # the listener's own words, in the details


@pytest.mark.django_db
def test_no_listener_heartbeat_means_no_listener(users, testbed):
    assert light(overview(users["viewer"], testbed), "broker") == "no listener"


@pytest.mark.django_db
def test_staff_see_where_the_broker_and_listeners_are_members_do_not(users, testbed, settings):
    settings.MQTT_URL = "mqtt://secret-user:secret-pass@broker.example:1884"
    status.record("listener-on-host-x", state="connected", since=time.time())
    member = overview(users["operator"], testbed)
    staff = overview(users["staff"], testbed)
    assert "broker.example" not in member and "listener-on-host-x" not in member
    assert "broker.example:1884" in staff and "listener-on-host-x" in staff
    assert "secret-pass" not in staff  # never the credentials, not even to staff
    assert "since" in member  # members see the state and since when


@pytest.mark.django_db
def test_the_api_and_the_portal_read_the_same_summary(users, testbed, client_for):
    status.record("listener-1", state="disconnected", since=time.time())
    assert client_for(users["viewer"]).get("/api/v1/broker/").json()["state"] == "disconnected"
    assert light(overview(users["viewer"], testbed), "broker") == "disconnected"
    body = client_for(users["viewer"]).get("/api/v1/broker/").json()
    assert body["url"] == "" and "client_id" not in body["listeners"][0]


@pytest.mark.django_db
def test_the_polled_fragment_follows_the_page_rules(users, testbed):
    url = reverse("portal:status", kwargs={"slug": testbed.slug})
    status.record("listener-1", state="connected", since=time.time())
    answer = browser(users["viewer"]).get(url)
    assert answer.status_code == 200 and light(answer.content.decode(), "broker") == "connected"
    assert "<html" not in answer.content.decode()  # a fragment, not a page
    status.record("listener-1", state="disconnected", since=time.time())
    assert light(browser(users["viewer"]).get(url).content.decode(), "broker") == "disconnected"
    assert browser(users["outsider"]).get(url).status_code == 404
    assert Client().get(url).status_code == 302


@pytest.mark.django_db
def test_the_page_polls_the_fragment_and_works_without_it(users, testbed):
    html = overview(users["viewer"], testbed)
    fragment = reverse("portal:status", kwargs={"slug": testbed.slug})
    assert f'hx-get="{fragment}"' in html and 'hx-trigger="every 2s, vlp-refresh"' in html
    assert "portal/status.js" in html


@pytest.mark.django_db
def test_the_home_page_shows_the_broker_to_members_and_staff_only(users, testbed, make_user):
    status.record("listener-1", state="connected", since=time.time())
    assert light(browser(users["viewer"]).get("/").content.decode(), "broker") == "connected"
    assert light(browser(users["staff"]).get("/").content.decode(), "broker") == "connected"
    assert 'data-light="broker"' not in browser(users["outsider"]).get("/").content.decode()
    assert 'data-light="broker"' not in Client().get("/").content.decode()
    home_fragment = reverse("portal:status_home")
    assert light(browser(users["viewer"]).get(home_fragment).content.decode(), "broker") == "connected"
    assert browser(users["outsider"]).get(home_fragment).content == b""
    assert 'data-light="network-server"' not in browser(users["viewer"]).get(home_fragment).content.decode()


@pytest.mark.django_db
def test_a_testbed_without_an_application_id_has_its_network_server_not_configured(users, testbed, monkeypatch):
    class Unconfigured:
        def application_id(self, testbed):
            raise NotConfigured(f"testbed {testbed.slug} has no network-server application id")

    monkeypatch.setattr("portal.views.status.get_network_server", Unconfigured)
    html = overview(users["viewer"], testbed)
    assert light(html, "network-server") == "not configured" and "application id" in html


# --- the robot: asked briefly, the answer kept


class _Settings(http.server.BaseHTTPRequestHandler):
    def do_GET(self):
        body = json.dumps({"exposure_us": 100, "gain": 1.0, "width": 640, "height": 480}).encode()
        self.send_response(200)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    def log_message(self, *args):
        pass


@pytest.fixture
def answering_robot(testbed, settings):
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), _Settings)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    url = f"http://127.0.0.1:{server.server_port}"
    settings.ROBOT_ALLOWED_ORIGINS = [url]
    yield Robot.objects.create(testbed=testbed, base_url=url, height_m=1.2)
    server.shutdown()


@pytest.fixture
def silent_robot(testbed, settings):
    """A robot that takes the connection and never answers (a hung robot, the worst case)."""
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(16)
    url = f"http://127.0.0.1:{listener.getsockname()[1]}"
    settings.ROBOT_ALLOWED_ORIGINS = [url]
    yield Robot.objects.create(testbed=testbed, base_url=url, height_m=1.2)
    listener.close()


@pytest.mark.django_db
def test_a_robot_that_answers_is_green(users, answering_robot, testbed):
    html = overview(users["viewer"], testbed)
    assert light(html, "robot") == "answers" and answering_robot.base_url in html


@pytest.mark.django_db
def test_a_hung_robot_costs_one_page_under_a_second_and_the_next_ones_nothing(users, silent_robot, testbed):
    start = time.monotonic()
    html = overview(users["viewer"], testbed)
    first = time.monotonic() - start
    assert light(html, "robot") == "no answer" and "no answer from the robot" in html
    assert first < detection_limits.ROBOT_CHECK_TIMEOUT_S + 0.5
    start = time.monotonic()
    assert light(overview(users["viewer"], testbed), "robot") == "no answer"
    assert time.monotonic() - start < 0.3  # the kept answer, not a second wait


@pytest.mark.django_db
def test_while_one_request_asks_the_robot_the_others_do_not_wait(users, silent_robot, testbed):
    from django.core.cache import cache

    cache.add(f"robot-check:{silent_robot.pk}:{silent_robot.base_url}:asking", 1, timeout=5)
    start = time.monotonic()
    assert light(overview(users["viewer"], testbed), "robot") == "checking"
    assert time.monotonic() - start < 0.3


@pytest.mark.django_db
def test_a_robot_address_no_longer_allowed_is_not_asked(users, testbed, settings, monkeypatch):
    Robot.objects.create(testbed=testbed, base_url="http://127.0.0.1:8081", height_m=1.2)
    settings.ROBOT_ALLOWED_ORIGINS = []
    asked = []
    monkeypatch.setattr(detection_services.RobotClient, "get_settings", lambda self: asked.append(1))
    html = overview(users["viewer"], testbed)
    assert light(html, "robot") == "no answer" and "not usable" in html and not asked
