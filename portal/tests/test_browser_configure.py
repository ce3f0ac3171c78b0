"""The configuration page in a real Chromium against the real platform (``simulator.harness``:
uvicorn, a Celery worker, the listener, the virtual network server, Mosquitto, PostgreSQL).

One platform for the module. Each password user of the harness's seed (``simulator.harness.LOGINS``)
logs in once, through the login form (``log_in``), and each test's browser gets that session's
cookie; what a test changed is checked through the REST API.
Without the services or Chromium they skip, except in CI, where they fail.
"""

import http.cookiejar
import re
import urllib.parse
import urllib.request

import pytest
from playwright.sync_api import expect

from configs.tests.conftest import require_integration_services
from simulator.harness import LOGINS, Platform

pytestmark = [pytest.mark.browser, pytest.mark.integration]

SLUG = "it-portal"
WAIT_MS = 15_000  # for anything that goes through the worker, the broker and the simulator
# Seconds from a downlink to the node's report in the virtual network server: long enough that a
# new configuration's rows are on the page, on their way, before they are applied.
REPORT_DELAY_S = "3"
PLAYWRIGHT_EXPECT_TIMEOUT_MS = 5_000  # Playwright's own default, restored after each test


@pytest.fixture(autouse=True)
def _patient_expect():
    """Every expectation of this module waits up to WAIT_MS (a loaded machine is slow), then back."""
    expect.set_options(timeout=WAIT_MS)
    yield
    expect.set_options(timeout=PLAYWRIGHT_EXPECT_TIMEOUT_MS)


@pytest.fixture(scope="module")
def platform():
    require_integration_services()
    running = Platform(
        # US915 DR13: 13 ms on air and no duty-cycle rule, so downlinks leave at once.
        [{"slug": SLUG, "region": "US915", "dr": 13, "nodes": 4, "eui_prefix": "70b3d57ed1"}],
        simulator=[
            "--airtime-scale",
            "0",
            "--report-delay",
            REPORT_DELAY_S,
            "--alive-interval",
            "0",
            "--region",
            "US915",
            "--data-rate",
            "13",
        ],
    ).start()
    yield running
    running.stop()


@pytest.fixture(scope="module")
def sessions(platform):
    """Each password user's session cookie, logged in once for the module (a password check
    costs the machine about a second: not once per test)."""
    cookies = {}

    def session(username):
        if username not in cookies:
            cookies[username] = log_in(platform, username)
        return cookies[username]

    return session


def log_in(platform, username) -> str:
    """The login form, posted as a browser posts it: its CSRF token, then the session cookie."""
    jar = http.cookiejar.CookieJar()
    opener = urllib.request.build_opener(urllib.request.HTTPCookieProcessor(jar))
    form = opener.open(f"{platform.origin}/accounts/login/", timeout=30).read().decode()
    token = re.search(r'name="csrfmiddlewaretoken" value="([^"]+)"', form).group(1)
    body = urllib.parse.urlencode({"username": username, "password": LOGINS[username], "csrfmiddlewaretoken": token})
    opener.open(f"{platform.origin}/accounts/login/", body.encode(), timeout=30).read()
    return next(cookie.value for cookie in jar if cookie.name == "sessionid")


def open_configure(page, platform, sessions, username):
    page.set_default_timeout(WAIT_MS)
    page.context.add_cookies([{"name": "sessionid", "value": sessions(username), "url": platform.origin}])
    page.goto(f"{platform.origin}/testbeds/{SLUG}/configure/")
    expect(page.locator(".testbed-name .role")).to_have_text("manager" if username == "operator" else username)
    expect(page.locator(".handle").first).to_be_visible()  # the page's script is running


def entry(page, name):
    return page.locator(f'#node-order li[data-name="{name}"]')


def fill_pwm(page, frequency, duty, step, names):
    page.fill("#id_frequency_hz", str(frequency))
    page.fill("#id_duty_cycle_pct", str(duty))
    page.fill("#id_step_frequency_hz", str(step))
    for name in names:
        entry(page, name).locator("input[name=nodes]").check()


def preview_frequencies(page):
    return page.locator('#preview td[data-param="frequency_hz"]')


def latest_rows(platform):
    status, body = platform.api("GET", f"/api/v1/configurations/?testbed={SLUG}")
    assert status == 200
    rows = body["results"][0]["node_configurations"]
    return body["results"][0]["id"], [(row["node"], row["frequency_hz"]) for row in rows]


def submit(page):
    page.click("#submit-configuration")
    expect(page.locator(".messages")).to_contain_text("queued for")


def test_nodes_reordered_by_drag_and_drop_get_their_frequencies_in_that_order(page, platform, sessions):
    open_configure(page, platform, sessions, "operator")
    fill_pwm(page, 1000, 30, 100, ["n0000", "n0001", "n0002"])
    expect(preview_frequencies(page)).to_have_text(["1000", "1100", "1200"])
    entry(page, "n0002").locator(".handle").drag_to(entry(page, "n0000"))  # up: it takes n0000's place
    expect(page.locator("#node-order li")).to_have_count(4)
    names = page.locator("#node-order li").evaluate_all("items => items.map(item => item.dataset.name)")
    assert names == ["n0002", "n0000", "n0001", "n0003"]
    expect(entry(page, "n0002").locator(".position-input")).to_have_value("1")
    expect(page.locator("#preview tbody tr td:nth-child(2)")).to_contain_text(["n0002", "n0000", "n0001"])
    expect(preview_frequencies(page)).to_have_text(["1000", "1100", "1200"])
    # Down: n0002 goes onto n0001's place, the last of the three.
    entry(page, "n0002").locator(".handle").drag_to(entry(page, "n0001"))
    expect(page.locator("#preview tbody tr td:nth-child(2)")).to_contain_text(["n0000", "n0001", "n0002"])
    entry(page, "n0001").locator(".handle").drag_to(entry(page, "n0000"))
    expect(page.locator("#preview tbody tr td:nth-child(2)")).to_contain_text(["n0001", "n0000", "n0002"])
    submit(page)
    _, rows = latest_rows(platform)
    assert rows == [("n0001", 1000), ("n0000", 1100), ("n0002", 1200)]


def test_nodes_reordered_by_keyboard_get_their_frequencies_in_that_order(page, platform, sessions):
    open_configure(page, platform, sessions, "operator")
    fill_pwm(page, 2000, 30, 100, ["n0000", "n0001", "n0002"])
    handle = entry(page, "n0002").locator(".handle")
    handle.focus()
    page.keyboard.press("ArrowUp")
    page.keyboard.press("ArrowUp")
    expect(handle).to_be_focused()  # the focus stays with the node that moves
    expect(page.locator("#order-status")).to_have_text("n0002 is now at position 1 of 4.")
    entry(page, "n0000").locator(".handle").focus()
    page.keyboard.press("End")
    expect(page.locator("#preview tbody tr td:nth-child(2)")).to_contain_text(["n0002", "n0001", "n0000"])
    expect(preview_frequencies(page)).to_have_text(["2000", "2100", "2200"])
    # The keyboard alone submits it too.
    page.focus("#submit-configuration")
    page.keyboard.press("Enter")
    expect(page.locator(".messages")).to_contain_text("queued for")
    _, rows = latest_rows(platform)
    assert rows == [("n0002", 2000), ("n0001", 2100), ("n0000", 2200)]


def test_a_configuration_appears_and_its_rows_reach_applied_without_a_reload(page, platform, sessions):
    open_configure(page, platform, sessions, "operator")
    page.evaluate("window.notReloaded = true")
    # Made elsewhere (the API) while the page is open: the page learns of it only live.
    euis = platform.nodes[SLUG]
    status, body = platform.api(
        "POST",
        "/api/v1/configurations/",
        {
            "testbed": SLUG,
            "modulation": "pwm",
            "nodes": [euis[3], euis[1]],
            "frequency_hz": 3000,
            "duty_cycle_pct": 60,
            "step": {"frequency_hz": 7},
        },
    )
    assert status == 201, body
    article = page.locator(f"#configuration-{body['id']}")
    labels = article.locator("[data-state-label]")
    expect(labels).to_have_count(2)
    expect(labels).to_have_text(["applied", "applied"])
    expect(article.locator("[data-progress]")).to_have_text("2 applied · 0 failed · 0 on the way")
    expect(article.locator("[data-completion]")).to_have_text("Finished.")
    # What each node reported generating (its timer's frequency, near the requested one).
    achieved = [
        re.compile(r"^generates 3000(\.0+)? Hz$|^generates 2999\.\d+ Hz$"),
        re.compile(r"^generates 300[67]\.\d+ Hz$"),
    ]
    expect(article.locator("tr[data-row] [data-detail]")).to_have_text(achieved)
    assert page.evaluate("window.notReloaded") is True


def test_a_configuration_submitted_on_the_page_is_followed_there_to_applied(page, platform, sessions):
    open_configure(page, platform, sessions, "operator")
    fill_pwm(page, 5000, 60, 7, ["n0003"])
    expect(page.locator("#preview .verdict")).to_contain_text("Ready to submit: 1 downlink(s)")
    submit(page)
    pk, rows = latest_rows(platform)
    assert rows == [("n0003", 5000)]
    article = page.locator(f"#configuration-{pk}")
    expect(article.locator("[data-state-label]")).to_have_text(["applied"])
    expect(article.locator("[data-completion]")).to_have_text("Finished.")


def test_a_viewer_sees_the_page_but_cannot_submit(page, platform, sessions):
    open_configure(page, platform, sessions, "viewer")
    button = page.locator("#submit-configuration")
    expect(button).to_be_disabled()
    reason = f"Only operators and managers of {SLUG} can do this; you are a viewer."
    expect(button).to_have_attribute("title", reason)
    expect(page.locator("#submit-reason")).to_have_text(reason)
    # The preview saves nothing, so a viewer may still see what a configuration would do.
    fill_pwm(page, 4000, 10, 1, ["n0000"])
    expect(page.locator("#preview .verdict")).to_contain_text("Ready to submit: 1 downlink(s)")
    for cancel in page.locator("#configurations button.danger").all():
        expect(cancel).to_be_disabled()
    status, body = platform.api("GET", f"/api/v1/configurations/?testbed={SLUG}")
    assert all(c["frequency_hz"] != 4000 for c in body["results"])


@pytest.mark.django_db(transaction=True)
def test_without_the_live_link_the_rows_are_polled_until_they_are_through(live_server, page, users, nodes):
    """The fallback: pytest-django's live server speaks no WebSocket, so the page polls the rows."""
    from configs.models import NodeConfiguration
    from configs.services import create_configuration

    configuration = create_configuration(
        testbed=nodes[0].testbed,
        user=users["operator"],
        modulation="pwm",
        nodes=nodes[:2],
        frequency_hz=600,
        duty_cycle_pct=50,
        step={"frequency_hz": 10},
    )
    page.set_default_timeout(WAIT_MS)
    page.goto(f"{live_server.url}/accounts/login/?next=/testbeds/{nodes[0].testbed.slug}/configure/")
    page.fill("input[name=username]", "viewer")
    page.fill("input[name=password]", "pw-viewer")
    page.click("button[type=submit]")
    labels = page.locator(f"#configuration-{configuration.pk} [data-state-label]")
    expect(labels).to_have_text(["queued", "queued"])
    page.evaluate("window.notReloaded = true")
    NodeConfiguration.objects.filter(configuration=configuration).update(
        state="applied", achieved_frequency_mhz=600_000
    )
    expect(labels).to_have_text(["applied", "applied"])
    assert page.evaluate("window.notReloaded") is True
    expect(page.locator(f"#configuration-{configuration.pk} [data-completion]")).to_have_text("Finished.")


@pytest.mark.django_db(transaction=True)
def test_without_scripts_the_order_is_the_position_numbers_and_the_form_posts(live_server, page, users, nodes):
    from configs.models import Configuration

    context = page.context.browser.new_context(java_script_enabled=False)
    plain = context.new_page()
    plain.set_default_timeout(WAIT_MS)
    plain.goto(f"{live_server.url}/accounts/login/?next=/testbeds/{nodes[0].testbed.slug}/configure/")
    plain.fill("input[name=username]", "operator")
    plain.fill("input[name=password]", "pw-operator")
    plain.click("button[type=submit]")
    expect(plain.locator(".handle").first).to_be_hidden()  # no script: no drag handles
    plain.fill("#id_frequency_hz", "700")
    plain.fill("#id_duty_cycle_pct", "25")
    plain.fill("#id_step_frequency_hz", "50")
    for node, position in ((nodes[0], "3"), (nodes[1], "1"), (nodes[2], "2")):
        plain.check(f'input[name=nodes][value="{node.pk}"]')
        plain.fill(f"#id_position_{node.pk}", position)
    plain.click("#submit-configuration")
    expect(plain.locator(".messages")).to_contain_text("queued for 3 node(s)")
    rows = Configuration.objects.get().node_configurations.order_by("position")
    assert [(row.node.name, row.frequency_hz) for row in rows] == [("node-2", 700), ("node-3", 750), ("node-1", 800)]
    # A refusal comes back beside its field, with what was typed kept (the form is fresh after a success).
    plain.fill("#id_frequency_hz", "0")
    plain.fill("#id_duty_cycle_pct", "25")
    plain.check(f'input[name=nodes][value="{nodes[0].pk}"]')
    plain.click("#submit-configuration")
    expect(plain.locator("#errors-frequency_hz")).to_contain_text("node-1")
    expect(plain.locator("#id_frequency_hz")).to_have_value("0")
    context.close()
