"""Fixtures shared by every app's tests: a testbed, its nodes and a user per role."""

import os
import shutil

import pytest
from django.contrib.auth import get_user_model
from rest_framework.test import APIClient

from nodes.choices import Role
from nodes.models import Membership, Node, Testbed

ROLES = ("viewer", "operator", "manager")
CHROMIUM = "/usr/bin/chromium"  # Debian's Chromium: browser tests download no browser


@pytest.fixture(scope="session")
def django_db_modify_db_settings(django_db_modify_db_settings_parallel_suffix):
    # No connection pool in tests: pooled connections stay open in worker threads and
    # would keep PostgreSQL from dropping the test database at the end.
    from django.db import connections

    connections["default"].settings_dict.get("OPTIONS", {}).pop("pool", None)


@pytest.fixture(autouse=True)
def _fast_password_hashing(settings):
    # The default hasher takes ~0.3 s a password by design; tests create many users.
    settings.PASSWORD_HASHERS = ["django.contrib.auth.hashers.MD5PasswordHasher"]


@pytest.fixture(autouse=True)
def _clear_cache():
    # Throttle counters live in the cache; tests must not throttle each other.
    from django.core.cache import cache

    cache.clear()
    yield
    cache.clear()


@pytest.fixture(autouse=True)
def _fresh_warning_budget(monkeypatch):
    # The listener's trace budget for warnings is per process and per testbed pk: a test
    # must not find it spent by the tests before it (pks repeat once the database is reset).
    from nodes import uplinks

    monkeypatch.setattr(uplinks, "_budget", uplinks.WarningBudget())


@pytest.fixture(autouse=True)
def virtual_registry(monkeypatch):
    """What the virtual network server's adapter writes to its registry (a retained message per
    device, nodes.network_servers.virtual): a stand-in for the broker, which unit tests have not.
    The integration tests reach the real broker and the real virtual server."""
    published = []

    class Broker:
        def publish(self, topic, payload, *, qos=1, retain=False, timeout=None):
            published.append((topic, payload, qos, retain))

    monkeypatch.setattr("nodes.network_servers.virtual.get_connection", lambda: Broker())
    return published


@pytest.fixture
def testbed(db):
    return Testbed.objects.create(name="Lab A", slug="lab-a", application_id="app-a")


@pytest.fixture
def other_testbed(db):
    return Testbed.objects.create(name="Lab B", slug="lab-b", application_id="app-b")


@pytest.fixture
def make_user(db):
    def make(username, *, role=None, testbed=None, staff=False):
        user = get_user_model().objects.create_user(username=username, password="pw-" + username, is_staff=staff)
        if role:
            Membership.objects.create(user=user, testbed=testbed, role=role)
        return user

    return make


@pytest.fixture
def users(make_user, testbed):
    """One user per role in ``testbed``, an outsider (member elsewhere) and a staff user."""
    people = {role: make_user(role, role=role, testbed=testbed) for role in ROLES}
    people["outsider"] = make_user("outsider")
    people["staff"] = make_user("staff", staff=True)
    people["anonymous"] = None
    return people


@pytest.fixture
def nodes(testbed):
    return [
        Node.objects.create(testbed=testbed, name=f"node-{i}", dev_eui=f"70b3d57ed00000{i:02x}", x=0.75 * i, y=0.0)
        for i in range(1, 4)
    ]


@pytest.fixture
def client_for():
    def make(user):
        client = APIClient()
        if user is not None:
            client.force_authenticate(user)
        return client

    return make


@pytest.fixture
def manager_client(users, client_for):
    return client_for(users[Role.MANAGER])


@pytest.fixture
def page(monkeypatch):
    """A page in a real Chromium (tests that use it skip or fail where it is missing)."""
    from playwright.sync_api import sync_playwright

    if not shutil.which(CHROMIUM):
        if os.environ.get("CI"):
            pytest.fail(f"{CHROMIUM} is missing in CI (apt-get install chromium)")
        pytest.skip(f"Debian's chromium is not installed at {CHROMIUM} (apt-get install chromium)")

    # Playwright's sync API keeps an event loop in this thread; the test's own
    # database work (fixtures, teardown) is still plain synchronous code.
    monkeypatch.setenv("DJANGO_ALLOW_ASYNC_UNSAFE", "true")
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(
            executable_path=CHROMIUM,
            args=[
                "--no-sandbox",
                "--disable-gpu",
                "--disable-background-networking",
                "--disable-component-update",
                "--no-first-run",
                "--disable-sync",
            ],
        )
        page = browser.new_page()
        yield page
        browser.close()
