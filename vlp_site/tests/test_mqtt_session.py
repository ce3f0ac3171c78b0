"""``BrokerConnection`` tells whether the broker still had its session, once it is subscribed again."""

from types import SimpleNamespace

import paho.mqtt.client as mqtt
import pytest

from vlp_site.mqtt.connection import BrokerAddress, BrokerConnection, BrokerUnavailable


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


def test_a_publish_that_paho_keeps_for_later_is_of_unknown_fate_one_refused_at_once_is_not(monkeypatch):
    broker = connection([])
    with pytest.raises(BrokerUnavailable) as refused:
        broker.publish("t", b"x")
    assert refused.value.handed_over is False  # not connected: paho never saw it
    monkeypatch.setattr(BrokerConnection, "connected", property(lambda self: True))
    # The connection dropped between the check and the publish: paho keeps the QoS 1 message.
    with pytest.raises(BrokerUnavailable) as kept:
        broker.publish("t", b"x", qos=1)
    assert kept.value.handed_over is True
