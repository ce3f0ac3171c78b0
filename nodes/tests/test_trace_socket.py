"""The live trace over a real Channels stack (auth, origin check, routing) with WebsocketCommunicator."""

import pytest
from asgiref.sync import sync_to_async
from channels.testing import WebsocketCommunicator
from django.contrib.auth import get_user_model
from django.db import connections
from rest_framework.authtoken.models import Token

from nodes.models import Membership, Testbed
from vlp_site.asgi import application
from vlp_site.trace.services import Event, emit, emit_many

pytestmark = pytest.mark.django_db(transaction=True)
ORIGIN = (b"origin", b"http://127.0.0.1:8000")


@pytest.fixture(autouse=True)
async def _close_worker_thread_connections():
    # Consumers reach the database from asgiref's worker thread; close that
    # thread's connection so PostgreSQL can drop the test database afterwards.
    yield
    await sync_to_async(connections.close_all)()


@sync_to_async
def setup_world():
    testbed = Testbed.objects.create(name="Lab A", slug="lab-a")
    Testbed.objects.create(name="Lab B", slug="lab-b")
    users = get_user_model().objects
    member = users.create_user("member", password="x")
    Membership.objects.create(user=member, testbed=testbed, role="viewer")
    outsider = users.create_user("outsider", password="x")
    for i in range(3):
        emit(testbed, "test.event", f"old {i}")
    return testbed, Token.objects.create(user=member).key, Token.objects.create(user=outsider).key


def connect(path, token=None, origin=ORIGIN):
    query = f"?token={token}" if token else ""
    headers = [origin] if origin else []
    return WebsocketCommunicator(application, f"{path}{query}", headers=headers)


async def test_a_member_gets_the_backlog_then_each_new_event_in_order():
    testbed, member_token, _ = await setup_world()
    communicator = connect("/ws/testbeds/lab-a/trace/", member_token)
    connected, _ = await communicator.connect()
    assert connected
    backlog = [(await communicator.receive_json_from())["event"]["message"] for _ in range(3)]
    assert backlog == ["old 0", "old 1", "old 2"]
    await sync_to_async(emit)(testbed, "node.added", "new one")
    await sync_to_async(emit)(testbed, "node.deleted", "another")
    first = await communicator.receive_json_from(timeout=2)
    second = await communicator.receive_json_from(timeout=2)
    assert (first["event"]["message"], second["event"]["kind"]) == ("new one", "node.deleted")
    await communicator.send_json_to({"type": "ping"})
    assert await communicator.receive_json_from() == {"type": "pong"}
    await communicator.disconnect()


async def test_events_of_another_testbed_are_not_sent():
    testbed, member_token, _ = await setup_world()
    other = await sync_to_async(Testbed.objects.get)(slug="lab-b")
    communicator = connect("/ws/testbeds/lab-a/trace/", member_token)
    await communicator.connect()
    for _ in range(3):
        await communicator.receive_json_from()
    await sync_to_async(emit)(other, "x", "not for you")
    assert await communicator.receive_nothing(timeout=0.3)
    await communicator.disconnect()


@pytest.mark.parametrize(
    ("path", "who"),
    [
        ("/ws/testbeds/lab-a/trace/", "anonymous"),
        ("/ws/testbeds/lab-a/trace/", "outsider"),
        ("/ws/testbeds/lab-b/trace/", "member"),
        ("/ws/testbeds/nowhere/trace/", "member"),
    ],
)
async def test_anyone_but_a_member_is_refused_at_connect(path, who):
    _, member_token, outsider_token = await setup_world()
    token = {"anonymous": None, "outsider": outsider_token, "member": member_token}[who]
    communicator = connect(path, token)
    connected, code = await communicator.connect()
    assert not connected
    await communicator.disconnect()


async def test_a_connection_from_a_foreign_origin_is_refused():
    _, member_token, _ = await setup_world()
    communicator = connect("/ws/testbeds/lab-a/trace/", member_token, origin=(b"origin", b"http://evil.example"))
    connected, _ = await communicator.connect()
    assert not connected


async def test_a_bad_token_is_treated_as_anonymous():
    await setup_world()
    communicator = connect("/ws/testbeds/lab-a/trace/", "not-a-token")
    connected, _ = await communicator.connect()
    assert not connected


async def test_events_emitted_together_arrive_one_frame_each_in_order():
    testbed, member_token, _ = await setup_world()
    communicator = connect("/ws/testbeds/lab-a/trace/", member_token)
    assert (await communicator.connect())[0]
    for _ in range(3):
        await communicator.receive_json_from()  # the backlog
    await sync_to_async(emit_many)(testbed, [Event("x.first", "one"), Event("x.second", "two")])
    first = await communicator.receive_json_from(timeout=2)
    second = await communicator.receive_json_from(timeout=2)
    assert (first["type"], first["event"]["kind"], second["event"]["kind"]) == ("event", "x.first", "x.second")
    await communicator.disconnect()


# --- rights are re-checked while the socket is open


async def _connected(path, token, backlog=3):
    communicator = connect(path, token)
    connected, _ = await communicator.connect()
    assert connected
    for _ in range(backlog):
        await communicator.receive_json_from()
    return communicator


async def _closed_with(communicator, code, timeout=2):
    output = await communicator.receive_output(timeout=timeout)
    return output == {"type": "websocket.close", "code": code}


def _deactivate(member):
    member.is_active = False
    member.save()


@pytest.mark.parametrize(
    "change",
    [
        lambda member: Membership.objects.filter(user=member).delete(),
        lambda member: _deactivate(member),
        lambda member: get_user_model().objects.get(pk=member.pk).delete(),
    ],
    ids=["membership removed", "user deactivated", "user deleted"],
)
async def test_a_member_who_loses_the_testbed_is_disconnected(change):
    testbed, member_token, _ = await setup_world()
    communicator = await _connected("/ws/testbeds/lab-a/trace/", member_token)
    member = await sync_to_async(lambda: Token.objects.get(key=member_token).user)()
    await sync_to_async(change)(member)
    assert await _closed_with(communicator, 4403)
    await sync_to_async(emit)(testbed, "after", "not for a former member")


async def test_a_change_that_keeps_the_right_keeps_the_socket():
    testbed, member_token, _ = await setup_world()
    communicator = await _connected("/ws/testbeds/lab-a/trace/", member_token)
    await sync_to_async(lambda: Membership.objects.filter(user__username="member").update(role="operator"))()
    await sync_to_async(lambda: Membership.objects.get(user__username="member").save())()
    await sync_to_async(emit)(testbed, "still", "here")
    assert (await communicator.receive_json_from(timeout=2))["event"]["message"] == "here"
    await communicator.disconnect()


async def test_an_unknown_websocket_path_is_closed_as_not_found():
    _, member_token, _ = await setup_world()
    communicator = connect("/ws/nowhere/", member_token)
    connected, code = await communicator.connect()
    assert (connected, code) == (False, 4404)


@pytest.mark.parametrize("frame", [{"text": "not json"}, {"text": "[" * 100_000}, {"bytes": b"\x00"}])
async def test_a_frame_that_is_not_json_is_answered_and_the_socket_stays(frame):
    _, member_token, _ = await setup_world()
    communicator = await _connected("/ws/testbeds/lab-a/trace/", member_token)
    await communicator.send_input({"type": "websocket.receive", **frame})
    assert (await communicator.receive_json_from())["type"] == "error"
    await communicator.send_json_to({"type": "ping"})
    assert await communicator.receive_json_from() == {"type": "pong"}
    await communicator.disconnect()


async def test_an_event_for_a_browser_that_has_just_left_is_dropped_without_an_error():
    # The server refuses a send once the client is gone (uvicorn raises RuntimeError): the socket
    # takes it as closed instead of failing the consumer with a traceback in the server's log.
    from nodes.sockets.trace import TraceConsumer

    consumer = TraceConsumer()
    consumer.closing = False
    consumer.channel_name = "test.channel"

    async def refused(message):
        raise RuntimeError("Unexpected ASGI message 'websocket.send', after sending 'websocket.close'")

    consumer.base_send = refused
    await consumer.send_json({"type": "event", "event": {}})
    assert consumer.closing is True
    await consumer.send_json({"type": "event", "event": {}})  # and nothing more is tried
