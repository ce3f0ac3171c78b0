"""A testbed's application id: one MQTT topic level, in its network server's syntax, one testbed each."""

import pytest
from django.core.exceptions import ValidationError
from django.db import IntegrityError, transaction

from nodes.management.commands.mqtt_listen import Command
from nodes.models import Testbed
from nodes.network_servers.ids import application_id_problem
from nodes.network_servers.virtual import VirtualNetworkServer
from vlp_site.mqtt import topics
from vlp_site.mqtt.connection import BrokerConnection, parse_mqtt_url

HOSTILE_IDS = ["x/#", "app-a/+", "#", "+", "a b", "$SYS", "app\x00", "app/", "ünïcode"]


def patch_testbed(client, value):
    return client.patch("/api/v1/testbeds/lab-a/", {"application_id": value}, format="json")


@pytest.mark.parametrize("value", HOSTILE_IDS)
def test_an_id_that_is_no_single_topic_level_is_refused_with_a_field_error(client_for, users, value):
    response = patch_testbed(client_for(users["staff"]), value)
    assert response.status_code == 400 and "application_id" in response.json()
    assert Testbed.objects.get(slug="lab-a").application_id == "app-a"


def test_each_network_server_applies_its_own_syntax():
    assert application_id_problem("0b6f3f62-8a3c-4e8e-9b5e-1d2c3b4a5f60", "chirpstack") is None
    assert application_id_problem("app-a", "chirpstack")  # not a UUID
    assert application_id_problem("vlp-lab@ttn", "tts") is None
    assert application_id_problem("Vlp_Lab", "tts")  # uppercase and underscore
    assert application_id_problem("ab", "tts")  # under 3 characters
    assert application_id_problem("lab.a@x", "virtual") is None


def test_the_network_servers_syntax_is_the_one_in_force(client_for, users, settings):
    settings.NETWORK_SERVER = "chirpstack"
    response = patch_testbed(client_for(users["staff"]), "not-a-uuid")
    assert response.status_code == 400 and "UUID" in response.json()["application_id"][0]
    uuid = "0b6f3f62-8a3c-4e8e-9b5e-1d2c3b4a5f60"
    assert patch_testbed(client_for(users["staff"]), uuid).status_code == 200


def test_another_testbeds_application_is_refused(client_for, users, other_testbed):
    response = patch_testbed(client_for(users["staff"]), "app-b")
    assert response.status_code == 400
    assert "already" in response.json()["application_id"][0]


def test_the_slug_another_testbed_uses_as_its_virtual_application_is_refused(client_for, users, other_testbed):
    Testbed.objects.filter(pk=other_testbed.pk).update(application_id="")
    response = patch_testbed(client_for(users["staff"]), "lab-b")
    assert response.status_code == 400 and "application_id" in response.json()


def test_a_manager_cannot_repoint_the_testbed_but_may_change_the_rest(client_for, users):
    manager = client_for(users["manager"])
    response = patch_testbed(manager, "app-new")
    assert response.status_code == 400 and "staff" in response.json()["application_id"][0]
    unchanged = manager.patch("/api/v1/testbeds/lab-a/", {"application_id": "app-a", "description": "x"}, format="json")
    assert unchanged.status_code == 200 and unchanged.json()["description"] == "x"
    assert patch_testbed(client_for(users["staff"]), "app-new").status_code == 200


def test_the_database_refuses_what_got_past_the_validators(testbed, other_testbed):
    with pytest.raises(IntegrityError), transaction.atomic():
        Testbed.objects.filter(pk=testbed.pk).update(application_id="x/#")
    with pytest.raises(IntegrityError), transaction.atomic():
        Testbed.objects.filter(pk=testbed.pk).update(application_id="app-b")


def test_the_admin_form_path_refuses_them_too(testbed, other_testbed):
    testbed.application_id = "app-b"
    with pytest.raises(ValidationError) as raised:
        testbed.full_clean()
    assert "application_id" in raised.value.message_dict
    testbed.application_id = "x/#"
    with pytest.raises(ValidationError):
        testbed.full_clean()


def test_the_broker_connection_refuses_an_invalid_filter_before_keeping_it():
    connection = BrokerConnection(parse_mqtt_url("mqtt://127.0.0.1:1"), client_id="t")
    for bad in ["x/#/y", "a+/b", "$share//x", "$share/g"]:
        with pytest.raises(topics.TopicError):
            connection.subscribe(bad, lambda message: None)
    assert connection.filters() == set()
    connection.subscribe("$share/vlp/application/a/device/+/event/+", lambda message: None)
    assert connection.filters() == {"$share/vlp/application/a/device/+/event/+"}


def test_one_bad_filter_leaves_the_listener_subscribed_to_every_other_testbed(testbed, other_testbed, monkeypatch):
    class OneBadFilter(VirtualNetworkServer):
        def event_filters(self, application_id):
            suffix = "/#/broken" if application_id == "app-a" else "/device/+/event/+"
            return [f"application/{application_id}{suffix}"]

    listener = Command()
    listener.setup(tick=0.05, client_id="t", network_server=OneBadFilter())
    listener.connection = BrokerConnection(parse_mqtt_url("mqtt://127.0.0.1:1"), client_id="t")
    listener.handles = {}
    listener.refresh_subscriptions()  # raised ValueError, and the listener hung, before
    assert set(listener.handles) == {"application/app-b/device/+/event/+"}
