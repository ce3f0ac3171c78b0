"""The MQTT console's rules, over the real Channels stack; the broker is a recording stand-in
(the integration suite runs the console against a real Mosquitto)."""

import pytest
from asgiref.sync import sync_to_async
from channels.testing import WebsocketCommunicator
from django.contrib.auth import get_user_model
from django.db import connections
from rest_framework.authtoken.models import Token

from nodes.models import Membership, Testbed
from nodes.sockets import mqtt_console
from vlp_site.asgi import application

pytestmark = pytest.mark.django_db(transaction=True)
ORIGIN = (b"origin", b"http://127.0.0.1:8000")
COMMAND = "application/app-a/device/70b3d57ed0000001/command/down"


class RecordingBroker:
    class address:
        display = "mqtt://stand-in"

    state = "connected"

    def __init__(self):
        self.published, self.subscribed = [], []

    def subscribe(self, topic_filter, callback, qos=1):
        self.subscribed.append(topic_filter)
        return len(self.subscribed)

    def unsubscribe(self, handle):
        pass

    def publish(self, topic, data, qos=0, retain=False):
        self.published.append((topic, data, qos, retain))


@pytest.fixture
def broker(monkeypatch):
    stand_in = RecordingBroker()
    monkeypatch.setattr(mqtt_console, "get_connection", lambda: stand_in)
    return stand_in


@pytest.fixture(autouse=True)
async def _close_worker_thread_connections():
    yield
    await sync_to_async(connections.close_all)()


@sync_to_async
def operator_token(role="operator"):
    testbed = Testbed.objects.create(name="Lab A", slug="lab-a", application_id="app-a")
    user = get_user_model().objects.create_user("op", password="x")
    Membership.objects.create(user=user, testbed=testbed, role=role)
    return Token.objects.create(user=user).key


async def open_console(token):
    communicator = WebsocketCommunicator(application, f"/ws/testbeds/lab-a/mqtt/?token={token}", headers=[ORIGIN])
    connected, _ = await communicator.connect()
    assert connected
    ready = await communicator.receive_json_from()
    assert ready["type"] == "ready" and ready["prefix"] == "application/app-a/"
    return communicator


async def test_a_viewer_gets_no_console(broker):
    token = await operator_token("viewer")
    communicator = WebsocketCommunicator(application, f"/ws/testbeds/lab-a/mqtt/?token={token}", headers=[ORIGIN])
    assert (await communicator.connect()) == (False, 4403)


@pytest.mark.parametrize(
    "topic",
    [
        "application/app-a/device/70b3d57ed0000001/event/up",  # forging the node's report
        "application/app-a/device/70b3d57ed0000001/event/txack",
        "application/app-a/device/70b3d57ed0000001/command/down/extra",
        "application/app-a/anything",
    ],
)
async def test_only_command_topics_may_be_published_to(broker, topic):
    communicator = await open_console(await operator_token())
    await communicator.send_json_to({"type": "publish", "topic": topic, "payload": "x"})
    answer = await communicator.receive_json_from()
    assert answer["type"] == "error" and "command topics" in answer["message"]
    assert COMMAND.replace("70b3d57ed0000001", "{dev_eui}") in answer["message"]
    assert broker.published == []
    await communicator.disconnect()


async def test_a_command_is_published_but_never_retained(broker):
    communicator = await open_console(await operator_token())
    await communicator.send_json_to({"type": "publish", "topic": COMMAND, "payload": "x", "retain": True})
    assert "retained" in (await communicator.receive_json_from())["message"]
    await communicator.send_json_to({"type": "publish", "topic": COMMAND, "payload": "{}", "qos": 1})
    assert (await communicator.receive_json_from())["type"] == "published"
    assert broker.published == [(COMMAND, b"{}", 1, False)]
    await communicator.disconnect()


async def test_an_operator_demoted_to_viewer_is_disconnected_and_can_publish_no_more(broker):
    communicator = await open_console(await operator_token())

    def demote():
        membership = Membership.objects.get(user__username="op")
        membership.role = "viewer"
        membership.save()

    await sync_to_async(demote)()
    assert await communicator.receive_output(timeout=2) == {"type": "websocket.close", "code": 4403}
    await communicator.send_json_to({"type": "publish", "topic": COMMAND, "payload": "{}"})
    assert broker.published == []


async def test_the_role_is_checked_before_each_action_even_without_a_notice(broker):
    communicator = await open_console(await operator_token())
    # A bulk update sends no signal, so no notice reaches the socket: the check before acting must hold.
    await sync_to_async(lambda: Membership.objects.filter(user__username="op").update(role="viewer"))()
    await communicator.send_json_to({"type": "publish", "topic": COMMAND, "payload": "{}"})
    assert await communicator.receive_output(timeout=2) == {"type": "websocket.close", "code": 4403}
    assert broker.published == []
