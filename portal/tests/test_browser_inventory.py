"""The inventory pages in a real Chromium: a manager adds, finds and retires a node; a viewer sees why the
controls are off; the plan opens a node; the members page on a phone; and, on the whole platform, a node
created in the (virtual) network server and a plan that follows a configuration live."""

import re

import pytest
from playwright.sync_api import expect

from configs.models import Configuration, NodeConfiguration
from nodes.models import Node

pytestmark = pytest.mark.browser
WAIT_MS = 15_000


def log_in(page, base_url, username, password):
    page.goto(f"{base_url}/accounts/login/")
    page.fill("input[name=username]", username)
    page.fill("input[name=password]", password)
    page.click("button[type=submit]")
    page.wait_for_url(f"{base_url}/")


def trace(page, kind, data):
    """A trace event as live.js hands it to the page."""
    page.evaluate(
        "([kind, data]) => document.dispatchEvent(new CustomEvent('vlp:trace', {detail: {kind, data}}))", [kind, data]
    )


@pytest.fixture
def served(live_server, settings):
    settings.ALLOWED_HOSTS = ["localhost", "127.0.0.1"]
    return live_server.url


@pytest.mark.django_db(transaction=True)
def test_a_manager_adds_a_node_finds_it_by_a_dev_eui_typed_anyhow_and_retires_it(page, served, users, testbed, nodes):
    log_in(page, served, "manager", "pw-manager")
    page.goto(f"{served}/testbeds/{testbed.slug}/nodes/")
    page.click("text=Add a node…")
    page.check("input[name=mode][value=add]")
    page.fill("input[name=name]", "corridor")
    page.fill("input[name=dev_eui]", "70b3d57ed00000aa")
    page.fill("input[name=x]", "3")
    page.fill("input[name=y]", "1")
    page.click("text=Save the node")
    expect(page.locator(".messages")).to_contain_text("Node corridor (70b3d57ed00000aa) added.", timeout=WAIT_MS)
    assert Node.objects.get(dev_eui="70b3d57ed00000aa").testbed == testbed

    page.goto(f"{served}/testbeds/{testbed.slug}/nodes/")
    page.fill("input[name=q]", "70-B3-D5-7E-D0-00-00-AA")
    page.click("button:text('Search')")
    rows = page.locator("#node-list tbody tr")
    expect(rows).to_have_count(1, timeout=WAIT_MS)
    expect(rows.first).to_contain_text("corridor")
    assert "q=70-B3-D5-7E-D0-00-00-AA" in page.url  # the search is in the address, as without scripts

    rows.first.locator("text=Retire…").click()
    expect(page.locator("h1")).to_contain_text("Retire corridor", timeout=WAIT_MS)
    page.click("text=Retire the node")
    expect(page.locator(".messages")).to_contain_text("retired; its history is kept", timeout=WAIT_MS)
    expect(page.locator("#node-list")).not_to_contain_text("corridor")
    assert Node.objects.get(dev_eui="70b3d57ed00000aa").retired_at is not None


@pytest.mark.django_db(transaction=True)
def test_a_viewer_sees_the_controls_disabled_with_the_reason(page, served, users, testbed, nodes):
    log_in(page, served, "viewer", "pw-viewer")
    page.goto(f"{served}/testbeds/{testbed.slug}/nodes/")
    reason = "Only managers of Lab A can do this; you are a viewer."
    retire = page.locator("#node-list button", has_text="Retire…").first
    expect(retire).to_be_disabled()
    expect(retire).to_have_attribute("title", reason)
    expect(page.locator("#add-node button")).to_be_disabled()
    expect(page.locator("#retire-node input[name=dev_eui]")).to_be_disabled()
    page.goto(f"{served}/testbeds/{testbed.slug}/members/")
    expect(page.locator("#members button", has_text="Change role").first).to_be_disabled()
    expect(page.locator("#members fieldset[disabled]").first).to_have_attribute("title", reason)


@pytest.mark.django_db(transaction=True)
def test_the_plan_shows_the_nodes_and_a_click_opens_one(page, served, users, testbed, nodes):
    log_in(page, served, "viewer", "pw-viewer")
    page.goto(f"{served}/testbeds/{testbed.slug}/")
    glyphs = page.locator(".room-map a.node")
    expect(glyphs).to_have_count(3, timeout=WAIT_MS)
    expect(page.locator(".room-map a.node .label")).to_have_text(["node-1", "node-2", "node-3"])
    # The page follows the trace (here dispatched as live.js would, the WSGI test server has no sockets):
    # a configuration on its way to node-1 is asked for and drawn; an alive reading and a pose at once.
    configuration = Configuration.objects.create(testbed=testbed, modulation="pwm", frequency_hz=300, duty_cycle_pct=50)
    NodeConfiguration.objects.create(
        configuration=configuration,
        node=nodes[0],
        position=0,
        modulation="pwm",
        frequency_hz=300,
        duty_cycle_pct=50,
        payload=b"\x01",
        state="sent",
    )
    first = page.locator(f'.room-map a.node[data-dev-eui="{nodes[0].dev_eui}"]')
    expect(first).not_to_have_class(re.compile(r"\bpending\b"))
    trace(page, "delivery.sent", {"dev_eui": nodes[0].dev_eui, "state": "sent"})
    expect(first).to_have_class(re.compile(r"\bpending pending-sent\b"), timeout=WAIT_MS)
    expect(first.locator("title")).to_contain_text("about to show PWM 300 Hz, 50 % (sent)")
    trace(
        page,
        "node.alive",
        {
            "dev_eui": nodes[0].dev_eui,
            "battery_mv": 2900,
            "temperature_c": 21.5,
            "last_seen_at": "2030-01-01T00:00:00+00:00",
        },
    )
    expect(first).to_have_class(re.compile(r"\bbattery-low\b"), timeout=WAIT_MS)
    trace(page, "capture.done", {"capture": 7, "pose": {"x": 1.0, "y": 0.0, "yaw": 0.0}})
    expect(page.locator(".room-map .robot")).not_to_have_attribute("hidden", "", timeout=WAIT_MS)
    expect(page.locator(".room-map .robot title")).to_have_text("Robot at x=1.00 m, y=0.00 m, heading 0°")

    page.locator(f'.room-map a.node[data-dev-eui="{nodes[1].dev_eui}"]').click()
    page.wait_for_url(f"{served}/testbeds/{testbed.slug}/nodes/{nodes[1].dev_eui}/", timeout=WAIT_MS)
    expect(page.locator("h1")).to_contain_text("node-2")


@pytest.mark.django_db(transaction=True)
def test_the_members_page_works_on_a_phone(page, served, users, testbed):
    page.set_viewport_size({"width": 375, "height": 740})
    log_in(page, served, "manager", "pw-manager")
    page.goto(f"{served}/testbeds/{testbed.slug}/members/")
    assert page.evaluate("document.documentElement.scrollWidth") <= 375  # nothing sticks out sideways
    viewer = page.locator('li.member[data-username="viewer"]')
    box = viewer.locator("button", has_text="Change role").bounding_box()
    assert box and box["x"] >= 0 and box["x"] + box["width"] <= 375
    viewer.locator("select[name=role]").select_option("operator")
    viewer.locator("button", has_text="Change role").click()
    expect(page.locator("#members .messages")).to_contain_text("viewer is now operator.", timeout=WAIT_MS)
    expect(page.locator('li.member[data-username="viewer"] .role')).to_have_text("operator")
    # The last manager cannot step down: the reason appears beside the member.
    manager = page.locator('li.member[data-username="manager"]')
    manager.locator("select[name=role]").select_option("viewer")
    manager.locator("button", has_text="Change role").click()
    expect(page.locator('li.member[data-username="manager"] .errorlist')).to_have_text(
        "A testbed keeps at least one manager.", timeout=WAIT_MS
    )


# --- on the whole platform (uvicorn, worker, listener, Mosquitto, the virtual network server)


@pytest.fixture(scope="module")
def platform():
    from configs.tests.conftest import require_integration_services
    from simulator.harness import Platform

    require_integration_services()
    spec = [{"slug": "it-portal", "region": "US915", "dr": 13, "nodes": 3, "eui_prefix": "70b3d57e00"}]
    try:
        running = Platform(spec).start()
    except TimeoutError:  # the harness waits 20 s for each process; a loaded machine gets a second chance
        running = Platform(spec).start()
    yield running
    running.stop()


@pytest.mark.integration
def test_a_manager_creates_a_node_in_the_network_server_then_the_plan_follows_its_light(page, platform):
    base = platform.origin
    log_in(page, base, "operator", "it-operator")  # the harness's user, manager of its testbeds
    page.goto(f"{base}/testbeds/it-portal/nodes/add/")
    page.check("input[name=mode][value=create]")
    page.fill("input[name=name]", "created")
    page.fill("input[name=dev_eui]", "70-B3-D5-7E-00-AB-CD-EF")
    page.fill("input[name=app_key]", "2b7e151628aed2a6abf7158809cf4f3c")
    page.fill("input[name=x]", "1")
    page.fill("input[name=y]", "1")
    page.click("text=Save the node")
    expect(page.locator(".messages")).to_contain_text("created in the network server and added", timeout=WAIT_MS)
    assert "2b7e151628aed2a6abf7158809cf4f3c" not in page.content()

    page.goto(f"{base}/testbeds/it-portal/")
    glyph = page.locator('.room-map a.node[data-dev-eui="70b3d57e00abcdef"]')
    expect(glyph).to_have_class(re.compile(r"\blight-unknown\b"), timeout=WAIT_MS)
    expect(page.locator("[data-live-state]")).to_have_text("Live updates: on.", timeout=WAIT_MS)
    status, body = platform.api(
        "POST",
        "/api/v1/configurations/",
        {
            "testbed": "it-portal",
            "modulation": "pwm",
            "nodes": ["70b3d57e00abcdef"],
            "frequency_hz": 250,
            "duty_cycle_pct": 40,
        },
    )
    assert status == 201, body
    # queued → published → sent → applied, each a trace event; the glyph ends lit, nothing on its way.
    expect(glyph).to_have_class(re.compile(r"\blight-lit\b"), timeout=WAIT_MS)
    expect(glyph).not_to_have_class(re.compile(r"\bpending\b"), timeout=WAIT_MS)
    expect(glyph.locator("title")).to_contain_text("created: PWM 250 Hz, 40 %")
