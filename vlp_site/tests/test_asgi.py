"""The HTTP side of the ASGI application: Django's ASGIHandler with the whole middleware stack."""

import json

import pytest
from asgiref.sync import sync_to_async
from channels.testing import HttpCommunicator
from django.contrib.auth import get_user_model
from django.db import connections
from rest_framework.authtoken.models import Token

from vlp_site.asgi import application

pytestmark = pytest.mark.django_db(transaction=True)
HOST = [(b"host", b"127.0.0.1")]


@pytest.fixture(autouse=True)
async def _close_worker_thread_connections():
    yield
    await sync_to_async(connections.close_all)()


async def request(method, path, body=b"", headers=()):
    communicator = HttpCommunicator(application, method, path, body=body, headers=[*HOST, *headers])
    response = await communicator.get_response(timeout=10)
    # Django closes the response (request_finished: the request's database connection
    # goes back) after sending it; the application has finished only then.
    await communicator.wait(timeout=10)
    return response


async def test_a_request_passes_every_middleware():
    response = await request("GET", "/api/v1/broker/")
    headers = {name.lower(): value for name, value in response["headers"]}
    assert response["status"] == 401  # DRF answered: no credentials
    assert headers[b"x-frame-options"] == b"DENY"  # XFrameOptionsMiddleware
    assert headers[b"x-content-type-options"] == b"nosniff"  # SecurityMiddleware


async def test_a_token_post_reaches_the_view():
    user = await sync_to_async(get_user_model().objects.create_user)("ada", password="x")
    token = await sync_to_async(Token.objects.create)(user=user)
    response = await request(
        "POST",
        "/api/v1/configurations/",
        body=json.dumps({"testbed": "nowhere", "modulation": "off", "nodes": ["0011223344556677"]}).encode(),
        headers=[(b"authorization", f"Token {token.key}".encode()), (b"content-type", b"application/json")],
    )
    assert response["status"] == 400
    assert "testbed" in json.loads(response["body"])
