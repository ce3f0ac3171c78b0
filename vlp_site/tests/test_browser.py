"""A new user's first steps in a real Chromium: log in, open the API docs, find the nodes in the admin."""

import os

import pytest

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True)]


@pytest.fixture
def demo(django_user_model, settings):
    from django.core.management import call_command

    settings.ALLOWED_HOSTS = ["localhost", "127.0.0.1"]
    call_command("seed_demo", "--password", "demo-pass-123", stdout=open(os.devnull, "w"))


def log_in(page, live_server):
    page.goto(f"{live_server.url}/accounts/login/")
    page.fill("input[name=username]", "demo")
    page.fill("input[name=password]", "demo-pass-123")
    page.click("button[type=submit]")
    page.wait_for_url(f"{live_server.url}/")


def test_a_new_user_logs_in_and_sees_the_demo_testbed(page, live_server, demo):
    log_in(page, live_server)
    assert "Demo testbed" in page.inner_text("main")


def test_the_api_docs_list_the_endpoints_and_call_them_with_the_session(page, live_server, demo):
    log_in(page, live_server)
    page.goto(f"{live_server.url}/api/docs/")
    page.wait_for_selector("text=/api/v1/configurations/", timeout=15_000)
    status = page.evaluate("fetch('/api/v1/nodes/').then(r => r.json()).then(b => b.count)")
    assert status == 3


def test_the_admin_shows_the_demo_nodes_with_their_dev_euis(page, live_server, demo):
    page.goto(f"{live_server.url}/admin/login/?next=/admin/nodes/node/")
    page.fill("input[name=username]", "demo")
    page.fill("input[name=password]", "demo-pass-123")
    page.click("input[type=submit]")
    page.wait_for_selector("#result_list")
    text = page.inner_text("#result_list")
    assert "70b3d57ed0000001" in text and "node-3" in text
