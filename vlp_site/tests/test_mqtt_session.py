"""``BrokerConnection`` tells whether the broker still had its session, once it is subscribed again."""

from types import SimpleNamespace

import paho.mqtt.client as mqtt

from vlp_site.mqtt.connection import BrokerAddress, BrokerConnection


class FakeClient:
    """What paho's client is asked for in the connect callback."""

    def __init__(self):
        self.subscribed = []

    def subscribe(self, filters):
        self.subscribed.append(filters)
        return mqtt.MQTT_ERR_SUCCESS, 40 + len(self.subscribed)


OK = SimpleNamespace(is_failure=False)


def connection(sessions, **kwargs):
    return BrokerConnection(
        BrokerAddress("127.0.0.1", 1), client_id="t", on_session=lambda present, at: sessions.append(present), **kwargs
    )


def test_the_session_is_reported_when_the_resubscription_is_acknowledged_not_before():
    sessions = []
    broker = connection(sessions, clean_session=False)
    broker.subscribe("application/a/device/+/event/+", lambda message: None)
    client = FakeClient()
    broker._handle_connect(client, None, mqtt.ConnectFlags(session_present=False), OK, None)
    assert client.subscribed == [[("application/a/device/+/event/+", 1)]]
    assert sessions == []  # what others publish before the SUBACK may still go to no one
    broker._handle_subscribe(client, None, 99, [], None)  # another subscription's SUBACK
    assert sessions == []
    broker._handle_subscribe(client, None, 41, [], None)
    assert sessions == [False]
    broker._handle_subscribe(client, None, 41, [], None)
    assert sessions == [False]  # once per connect
    broker._handle_connect(client, None, mqtt.ConnectFlags(session_present=True), OK, None)
    broker._handle_subscribe(client, None, 42, [], None)
    assert sessions == [False, True]


def test_without_subscriptions_the_session_is_reported_at_the_connect():
    sessions = []
    broker = connection(sessions)
    broker._handle_connect(FakeClient(), None, mqtt.ConnectFlags(session_present=False), OK, None)
    assert sessions == [False]
