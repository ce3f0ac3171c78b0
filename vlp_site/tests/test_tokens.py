"""API tokens expire (API_TOKEN_TTL_S), are re-issued after expiry and revoked by logout."""

import datetime as dt

import pytest
from django.utils import timezone
from rest_framework.authtoken.models import Token
from rest_framework.test import APIClient

from vlp_site.authentication import expires_at, user_for_token

TTL_S = 3600


@pytest.fixture(autouse=True)
def _ttl(settings):
    settings.API_TOKEN_TTL_S = TTL_S


def _age(token: Token, seconds: float) -> None:
    Token.objects.filter(pk=token.pk).update(created=timezone.now() - dt.timedelta(seconds=seconds))


def _obtain(client, who="viewer"):
    return client.post("/api/v1/auth/token/", {"username": who, "password": f"pw-{who}"})


def test_the_token_comes_with_its_expiry(client, users):
    before = timezone.now()
    response = _obtain(client)
    assert response.status_code == 200
    body = response.json()
    token = Token.objects.get(key=body["token"])
    assert dt.datetime.fromisoformat(body["expires_at"]) == expires_at(token)
    assert before + dt.timedelta(seconds=TTL_S) <= expires_at(token) <= timezone.now() + dt.timedelta(seconds=TTL_S)
    # Asked again while it is valid: the same token, the same expiry.
    assert _obtain(client).json() == body


def test_a_token_older_than_the_ttl_is_refused_and_deleted(client, users):
    token = Token.objects.create(user=users["viewer"])
    _age(token, TTL_S - 60)
    assert client.get("/api/v1/testbeds/", HTTP_AUTHORIZATION=f"Token {token.key}").status_code == 200
    _age(token, TTL_S + 1)
    response = client.get("/api/v1/testbeds/", HTTP_AUTHORIZATION=f"Token {token.key}")
    assert response.status_code == 401 and response.json()["detail"] == "Token has expired."
    assert not Token.objects.filter(key=token.key).exists()
    again = client.get("/api/v1/testbeds/", HTTP_AUTHORIZATION=f"Token {token.key}")
    assert again.status_code == 401 and again.json()["detail"] == "Invalid token."


def test_an_expired_token_is_replaced_by_a_fresh_one_on_login(client, users):
    old = Token.objects.create(user=users["viewer"])
    _age(old, TTL_S + 1)
    body = _obtain(client).json()
    assert body["token"] != old.key
    assert not Token.objects.filter(key=old.key).exists()
    assert dt.datetime.fromisoformat(body["expires_at"]) > timezone.now() + dt.timedelta(seconds=TTL_S - 60)
    assert client.get("/api/v1/testbeds/", HTTP_AUTHORIZATION=f"Token {body['token']}").status_code == 200


def test_logout_revokes_the_callers_token_only(client, users):
    mine = _obtain(client).json()["token"]
    theirs = _obtain(client, "operator").json()["token"]
    response = client.post("/api/v1/auth/logout/", HTTP_AUTHORIZATION=f"Token {mine}")
    assert response.status_code == 204
    assert not Token.objects.filter(key=mine).exists() and Token.objects.filter(key=theirs).exists()
    assert client.get("/api/v1/testbeds/", HTTP_AUTHORIZATION=f"Token {mine}").status_code == 401
    assert client.post("/api/v1/auth/logout/", HTTP_AUTHORIZATION=f"Token {mine}").status_code == 401
    # Logging in again issues a new token.
    assert _obtain(client).json()["token"] not in (mine, theirs)


def test_logout_needs_a_token(users):
    session = APIClient()
    session.force_login(users["viewer"])
    assert session.post("/api/v1/auth/logout/").status_code == 401
    assert APIClient().post("/api/v1/auth/logout/").status_code == 401


def test_the_websocket_lookup_refuses_and_deletes_an_expired_token(users):
    token = Token.objects.create(user=users["viewer"])
    assert user_for_token(token.key) == users["viewer"]
    _age(token, TTL_S + 1)
    assert user_for_token(token.key) is None
    assert not Token.objects.filter(key=token.key).exists()
    assert user_for_token("0" * 40) is None
