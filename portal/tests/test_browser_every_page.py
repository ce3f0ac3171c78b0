"""Every page of the navigation in a real Chromium, for every role: it loads with no script error,
says whose it is, shows the controls a role may not use as disabled (each with its reason), and a
non-member gets 404 for every one of them."""

import pytest
from django.urls import reverse

from portal.tests.test_access import built_pages

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True)]
ROLES = ("viewer", "operator", "manager", "staff")
# Pages on which a viewer has controls that change something (each disabled, with the reason).
PAGES_WITH_CONTROLS = {"configure", "nodes", "detection", "mqtt", "members"}


@pytest.fixture
def served(live_server, settings):
    settings.ALLOWED_HOSTS = ["localhost", "127.0.0.1"]
    return live_server.url


def log_in(page, base_url, username):
    page.goto(f"{base_url}/accounts/login/")
    page.fill("input[name=username]", username)
    page.fill("input[name=password]", f"pw-{username}")
    page.click("button[type=submit]")
    page.wait_for_url(f"{base_url}/")


@pytest.mark.parametrize("who", ROLES)
def test_every_page_loads_for_every_role_without_a_script_error(page, served, users, testbed, nodes, who):
    errors = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    log_in(page, served, who)
    for name in built_pages():
        answer = page.goto(served + reverse(f"portal:{name}", kwargs={"slug": testbed.slug}))
        assert answer.status == 200, name
        page.wait_for_load_state("load")
        assert testbed.name in page.inner_text("header"), name
        # The navigation names every page, the current one marked.
        assert page.locator("nav.menu a[aria-current=page]").count() == 1, name
        if who == "viewer" and name in PAGES_WITH_CONTROLS:
            disabled = page.locator("[disabled][title^='Only ']")
            assert disabled.count() >= 1, f"{name}: a viewer's controls are not disabled with a reason"
    assert errors == [], errors


def test_a_non_member_gets_404_for_every_page(page, served, users, testbed):
    log_in(page, served, "outsider")
    for name in built_pages():
        answer = page.goto(served + reverse(f"portal:{name}", kwargs={"slug": testbed.slug}))
        assert answer.status == 404, name
        assert testbed.name not in page.content(), name
