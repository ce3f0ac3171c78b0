"""WebSocket authentication: the token as a subprotocol or ``?token=``, the Origin rule, expiry."""

import datetime as dt

import pytest
from asgiref.sync import sync_to_async
from channels.testing import WebsocketCommunicator
from django.conf import settings
from django.contrib.auth import get_user_model
from django.db import connections
from django.test import Client
from django.utils import timezone
from rest_framework.authtoken.models import Token

from nodes.models import Membership, Testbed
from vlp_site.asgi import application
from vlp_site.ws_auth import SUBPROTOCOL, TokenAuthMiddleware

pytestmark = pytest.mark.django_db(transaction=True)
ORIGIN = (b"origin", b"http://127.0.0.1:8000")
TRACE = "/ws/testbeds/lab-a/trace/"


@pytest.fixture(autouse=True)
async def _close_worker_thread_connections():
    yield
    await sync_to_async(connections.close_all)()


@sync_to_async
def member_token() -> Token:
    testbed = Testbed.objects.create(name="Lab A", slug="lab-a")
    member = get_user_model().objects.create_user("member", password="pw-member")
    Membership.objects.create(user=member, testbed=testbed, role="viewer")
    return Token.objects.create(user=member)


@sync_to_async
def session_cookie() -> bytes:
    client = Client()
    assert client.login(username="member", password="pw-member")
    return f"{settings.SESSION_COOKIE_NAME}={client.cookies[settings.SESSION_COOKIE_NAME].value}".encode()


async def connect(path=TRACE, headers=(), subprotocols=None):
    communicator = WebsocketCommunicator(application, path, headers=list(headers), subprotocols=subprotocols)
    connected, subprotocol = await communicator.connect()
    await communicator.disconnect()
    return connected, subprotocol


async def test_a_token_sent_as_a_subprotocol_is_accepted_and_the_subprotocol_answered():
    token = await member_token()
    assert await connect(headers=[ORIGIN], subprotocols=[SUBPROTOCOL, token.key]) == (True, SUBPROTOCOL)


async def test_a_token_client_without_an_origin_is_accepted():
    token = await member_token()
    assert await connect(subprotocols=[SUBPROTOCOL, token.key]) == (True, SUBPROTOCOL)
    connected, _ = await connect(f"{TRACE}?token={token.key}")  # the older query parameter still works
    assert connected


async def test_a_token_client_with_a_foreign_origin_is_refused():
    token = await member_token()
    foreign = (b"origin", b"http://evil.example")
    assert not (await connect(headers=[foreign], subprotocols=[SUBPROTOCOL, token.key]))[0]


async def test_a_session_cookie_needs_an_allowed_origin():
    await member_token()
    cookie = (b"cookie", await session_cookie())
    assert (await connect(headers=[cookie, ORIGIN]))[0]
    assert not (await connect(headers=[cookie]))[0]
    assert not (await connect(headers=[cookie, (b"origin", b"http://evil.example")]))[0]


async def test_a_bad_or_missing_token_without_an_origin_is_refused():
    await member_token()
    assert not (await connect(subprotocols=[SUBPROTOCOL, "0" * 40]))[0]
    assert not (await connect(f"{TRACE}?token=nope"))[0]
    assert not (await connect(subprotocols=[SUBPROTOCOL]))[0]
    assert not (await connect())[0]


async def test_an_expired_token_is_refused_and_deleted():
    token = await member_token()
    created = timezone.now() - dt.timedelta(seconds=settings.API_TOKEN_TTL_S + 1)
    await sync_to_async(Token.objects.filter(pk=token.pk).update)(created=created)
    assert not (await connect(headers=[ORIGIN], subprotocols=[SUBPROTOCOL, token.key]))[0]
    assert not await sync_to_async(Token.objects.filter(pk=token.pk).exists)()


async def test_the_application_never_sees_the_key():
    token = await member_token()
    seen = {}

    async def inner(scope, receive, send):
        seen.update(scope)
        await send({"type": "websocket.accept"})

    sent = []

    async def send(message):
        sent.append(message)

    scope = {
        "type": "websocket",
        "path": TRACE,
        "query_string": f"a=1&token={token.key}".encode(),
        "subprotocols": ["other", SUBPROTOCOL, token.key],
        "headers": [],
    }
    await TokenAuthMiddleware(inner)(scope, None, send)
    assert token.key not in repr(seen) and seen["query_string"] == b"a=1"
    assert seen["subprotocols"] == ["other", SUBPROTOCOL] and seen["token_authenticated"] is True
    assert seen["user"].username == "member"
    assert sent == [{"type": "websocket.accept", "subprotocol": SUBPROTOCOL}]
