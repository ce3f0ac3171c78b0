"""Every password path is throttled by account and by client; X-Forwarded-For counts only from a named proxy."""

import pytest
from django.contrib.auth import get_user_model
from django.test import Client
from rest_framework.test import APIClient

from vlp_site.client_address import client_address

PATHS = ["/accounts/login/", "/admin/login/", "/api-auth/login/"]


@pytest.fixture
def account(db, settings):
    settings.LOGIN_FAILURES_PER_ACCOUNT = 3
    settings.LOGIN_FAILURES_PER_CLIENT = 5
    return get_user_model().objects.create_user("alice", password="right-pw-123", is_staff=True)


def form_login(path, username, password, address="10.0.0.1", forwarded=None):
    extra = {"REMOTE_ADDR": address}
    if forwarded:
        extra["HTTP_X_FORWARDED_FOR"] = forwarded
    return Client().post(path, {"username": username, "password": password}, **extra)


def signed_in(response) -> bool:
    return response.status_code == 302


@pytest.mark.parametrize("path", PATHS)
def test_an_account_is_locked_after_its_failures_whatever_the_address(account, path):
    for i in range(3):
        assert not signed_in(form_login(path, "alice", "wrong", address=f"10.0.1.{i}"))
    locked = form_login(path, "alice", "right-pw-123", address="10.0.2.1")
    assert not signed_in(locked) and "Too many failed sign-ins" in locked.content.decode()


@pytest.mark.parametrize("path", PATHS)
def test_a_client_is_locked_after_its_failures_whatever_the_account(account, path):
    for i in range(5):
        form_login(path, f"nobody-{i}", "wrong")
    assert "Too many failed sign-ins" in form_login(path, "alice", "right-pw-123").content.decode()
    assert signed_in(form_login(path, "alice", "right-pw-123", address="10.0.0.2"))


def test_rotating_x_forwarded_for_does_not_escape_the_client_limit(account):
    for i in range(5):
        form_login("/accounts/login/", f"nobody-{i}", "wrong", forwarded=f"198.51.100.{i}")
    response = form_login("/accounts/login/", "alice", "right-pw-123", forwarded="203.0.113.9")
    assert "Too many failed sign-ins" in response.content.decode()


def test_the_token_endpoint_counts_failures_with_the_other_paths(account):
    for _ in range(2):
        form_login("/admin/login/", "alice", "wrong")
    api = APIClient(REMOTE_ADDR="10.0.0.7")
    assert api.post("/api/v1/auth/token/", {"username": "alice", "password": "wrong"}, format="json").status_code == 400
    refused = api.post("/api/v1/auth/token/", {"username": "alice", "password": "right-pw-123"}, format="json")
    assert refused.status_code == 400 and "Too many failed sign-ins" in str(refused.json())


def test_the_token_endpoints_rate_ignores_a_rotated_forwarded_for(account, settings):
    settings.REST_FRAMEWORK = {**settings.REST_FRAMEWORK, "DEFAULT_THROTTLE_RATES": {"auth": "3/min"}}
    from rest_framework.settings import api_settings
    from rest_framework.throttling import SimpleRateThrottle

    api_settings.reload()
    SimpleRateThrottle.THROTTLE_RATES = api_settings.DEFAULT_THROTTLE_RATES
    try:
        api = APIClient()
        codes = [
            api.post(
                "/api/v1/auth/token/", {"username": f"x{i}", "password": "y"}, HTTP_X_FORWARDED_FOR=f"192.0.2.{i}"
            ).status_code
            for i in range(4)
        ]
    finally:
        settings.REST_FRAMEWORK = {**settings.REST_FRAMEWORK}
        api_settings.reload()
        SimpleRateThrottle.THROTTLE_RATES = api_settings.DEFAULT_THROTTLE_RATES
    assert codes[-1] == 429


def test_a_success_clears_the_accounts_count(account):
    for _ in range(2):
        form_login("/accounts/login/", "alice", "wrong")
    assert signed_in(form_login("/accounts/login/", "alice", "right-pw-123"))
    for _ in range(2):
        form_login("/accounts/login/", "alice", "wrong", address="10.0.0.3")
    assert signed_in(form_login("/accounts/login/", "alice", "right-pw-123", address="10.0.0.4"))


def test_forwarded_for_is_read_only_from_a_trusted_proxy(settings):
    meta = {"REMOTE_ADDR": "10.0.0.1", "HTTP_X_FORWARDED_FOR": "203.0.113.5, 10.0.0.9"}
    assert client_address(meta) == "10.0.0.1"
    settings.TRUSTED_PROXIES = ["10.0.0.0/24"]
    assert client_address(meta) == "203.0.113.5"  # 10.0.0.9 is a proxy of ours too
    assert client_address({"REMOTE_ADDR": "192.0.2.1", "HTTP_X_FORWARDED_FOR": "203.0.113.5"}) == "192.0.2.1"
    assert client_address({"REMOTE_ADDR": "10.0.0.1", "HTTP_X_FORWARDED_FOR": "junk"}) == "10.0.0.1"
