"""The live parts of the portal in a real Chromium against the real platform (simulator.harness):
the MQTT console through the real broker, the broker light when the broker goes and comes back,
and the trace page's live rows, filtered, with hostile text shown as text."""

import random

import pytest
import redis
from playwright.sync_api import expect

from configs.tests.conftest import require_integration_services
from simulator.harness import Platform

pytestmark = [pytest.mark.browser, pytest.mark.integration]

SLUG = "it-portal"
WAIT_MS = 15_000


def private_redis_url() -> str:
    """An empty Redis database of the machine's server: the listeners' heartbeats of other
    platforms running at the same time (other test runs) must not light our broker light."""
    candidates = list(range(1, 13))
    random.shuffle(candidates)
    for number in candidates:
        url = f"redis://127.0.0.1:6379/{number}"
        client = redis.Redis.from_url(url, socket_timeout=2)
        try:
            if client.dbsize() == 0:
                return url
        finally:
            client.close()
    pytest.skip("no empty Redis database for a private platform")


@pytest.fixture(scope="module")
def platform():
    require_integration_services()
    spec = [{"slug": SLUG, "nodes": 2, "eui_prefix": "70b3d57ef0"}]
    # A machine busy with other runs can take longer than the harness's usual waits to start it.
    running = Platform(spec, env={"REDIS_URL": private_redis_url()}).start()
    yield running
    running.stop()


def log_in(page, platform):
    page.goto(f"{platform.origin}/accounts/login/")
    page.fill("input[name=username]", "operator")
    page.fill("input[name=password]", "it-operator")
    page.click("button[type=submit]")
    page.wait_for_url(f"{platform.origin}/")


def test_the_mqtt_console_round_trip_through_the_real_broker(page, platform):
    log_in(page, platform)
    page.goto(f"{platform.origin}/testbeds/{SLUG}/mqtt/")
    expect(page.locator("#mqtt-link")).to_contain_text("ready", timeout=WAIT_MS)
    command_filter = f"application/{SLUG}/device/+/command/down"
    page.fill("#subscribe-filter", command_filter)
    page.click("#subscribe-form button[type=submit]")
    expect(page.locator(f'#subscriptions li[data-filter="{command_filter}"]')).to_be_visible(timeout=WAIT_MS)

    topic = f"application/{SLUG}/device/{platform.nodes[SLUG][0]}/command/down"
    page.fill("#publish-topic", topic)
    page.fill("#publish-payload", '{"hello": "<b>console</b>"}')
    page.select_option("#publish-qos", "1")
    page.click("#publish-form button[type=submit]")
    expect(page.locator("#publish-done")).to_contain_text(f"Published to {topic}", timeout=WAIT_MS)
    row = page.locator("#messages tr").first
    expect(row).to_contain_text(topic, timeout=WAIT_MS)
    expect(row).to_contain_text('{"hello": "<b>console</b>"}')  # as text, not markup
    assert page.locator("#messages b").count() == 0

    # A filter outside the prefix: the console's own error, beside the field.
    page.fill("#subscribe-filter", "elsewhere/#")
    page.click("#subscribe-form button[type=submit]")
    expect(page.locator("#subscribe-filter-error")).to_contain_text("only topics below", timeout=WAIT_MS)
    expect(page.locator("#subscribe-filter")).to_have_attribute("aria-invalid", "true")
    # An event topic may not be published: the error beside the topic.
    page.fill("#publish-topic", f"application/{SLUG}/device/{platform.nodes[SLUG][0]}/event/up")
    page.click("#publish-form button[type=submit]")
    expect(page.locator("#publish-topic-error")).to_contain_text("command topics", timeout=WAIT_MS)


def test_the_trace_page_shows_live_events_filtered_by_level_and_hostile_text_as_text(page, platform):
    log_in(page, platform)
    page.goto(f"{platform.origin}/testbeds/{SLUG}/trace/?level=warning")
    expect(page.locator("#trace-link")).to_contain_text("live", timeout=WAIT_MS)
    hostile = '<img src=x onerror="window.__pwned=1">'
    eui = platform.nodes[SLUG][0]
    # A node renamed (an info event, filtered out here) and then refused a configuration:
    # the refusal is a warning that names the node, hostile name and all.
    status, body = platform.api("PATCH", f"/api/v1/nodes/{eui}/", {"name": hostile})
    assert status == 200, body
    status, body = platform.api(
        "POST",
        "/api/v1/configurations/",
        {"testbed": SLUG, "modulation": "pwm", "nodes": [eui], "frequency_hz": 100_001, "duty_cycle_pct": 50},
    )
    assert status == 400, body
    row = page.locator("#trace-rows [role=row]", has_text="Configuration rejected")
    expect(row).to_have_count(1, timeout=WAIT_MS)
    expect(row.locator(".message")).to_contain_text(hostile)
    expect(row.locator(".level")).to_have_text("warning")
    assert page.locator("#trace-rows img").count() == 0
    assert page.evaluate("window.__pwned === undefined")
    assert page.locator("#trace-rows [data-level=info]").count() == 0  # the rename: not a warning

    # Pause holds new events and counts them; Resume shows them.
    page.click("#trace-pause")
    status, _ = platform.api(
        "POST",
        "/api/v1/configurations/",
        {"testbed": SLUG, "modulation": "pwm", "nodes": [eui], "frequency_hz": 0, "duty_cycle_pct": 50},
    )
    assert status == 400
    expect(page.locator("#trace-held")).to_contain_text("1 new event(s) held", timeout=WAIT_MS)
    assert page.locator("#trace-rows [role=row]", has_text="Configuration rejected").count() == 1
    page.click("#trace-pause")
    expect(page.locator("#trace-rows [role=row]", has_text="Configuration rejected")).to_have_count(2, timeout=WAIT_MS)

    # Without the filter, the info event is there too (server-rendered), as text.
    page.goto(f"{platform.origin}/testbeds/{SLUG}/trace/")
    expect(page.locator("#trace-rows [data-level=info]").first).to_be_visible(timeout=WAIT_MS)
    assert page.locator("#trace-rows img").count() == 0


def test_the_broker_light_turns_red_when_the_broker_stops_and_green_when_it_returns(page, platform):
    log_in(page, platform)
    page.goto(f"{platform.origin}/testbeds/{SLUG}/")
    broker = page.locator('#vlp-status [data-light="broker"]')
    expect(broker).to_have_attribute("data-state", "connected", timeout=WAIT_MS)
    expect(broker.locator("summary")).to_contain_text("Broker: connected")
    broker.locator("summary").click()  # the details stay open across refreshes
    expect(broker.locator(".light-details")).to_contain_text("Listeners")
    page.evaluate("window.__same_page = true")
    try:
        platform.mosquitto.stop()
        expect(broker).to_have_attribute("data-state", "disconnected", timeout=WAIT_MS)
        expect(broker.locator("summary")).to_contain_text("Broker: disconnected")
        expect(broker).to_have_class("light light-bad")
        expect(page.locator('#vlp-status [data-light="network-server"]')).to_have_attribute("data-state", "unreachable")
    finally:
        platform.mosquitto.start()
    expect(broker).to_have_attribute("data-state", "connected", timeout=20_000)
    expect(broker).to_have_attribute("open", "")
    assert page.evaluate("window.__same_page === true")  # no reload: the page changed in place
