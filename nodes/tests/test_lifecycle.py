"""Node lifecycle (thesis 5.2): create in the network server and here, add here only, delete from both."""

import json

import pytest
from django.core.exceptions import ValidationError
from django.core.management import call_command

from nodes import services
from nodes.models import Node
from nodes.network_servers import DeviceRefused, NetworkServerUnavailable
from nodes.network_servers.virtual import VirtualNetworkServer
from nodes.tests.chirpstack_grpc import DeviceService, serve
from vlp_site.trace.models import TraceEvent

APP_KEY = "2b7e151628aed2a6abf7158809cf4f3c"
EUI = "70b3d57ed00000aa"


class RecordingNetworkServer(VirtualNetworkServer):
    """A network server that remembers its devices and can be told to refuse or be away."""

    name = "recording"

    def __init__(self):
        self.devices, self.calls, self.refuse, self.away = {}, [], None, False

    def create_device(self, device, app_key):
        self.calls.append(("create", device.dev_eui))
        if self.away:
            raise NetworkServerUnavailable("ChirpStack at lab:8080 did not answer")
        if self.refuse:
            raise DeviceRefused(self.refuse)
        self.devices[device.dev_eui] = (device, app_key)

    def delete_device(self, application_id, dev_eui):
        self.calls.append(("delete", dev_eui))
        if self.away:
            raise NetworkServerUnavailable("ChirpStack at lab:8080 did not answer")
        return self.devices.pop(dev_eui, None) is not None


@pytest.fixture
def ns(monkeypatch):
    recording = RecordingNetworkServer()
    monkeypatch.setattr(services, "get_network_server", lambda: recording)
    return recording


def create(testbed, user, **extra):
    return services.create_node(testbed=testbed, user=user, app_key=APP_KEY, name="new", dev_eui=EUI, **extra)


def everything_stored():
    """Every text the platform kept: nodes and the trace."""
    rows = list(Node.objects.values()) + list(TraceEvent.objects.values("message", "data"))
    return json.dumps(rows, default=str).lower()


def test_create_puts_the_device_in_the_network_server_and_the_node_here(ns, testbed, users):
    node = create(testbed, users["manager"])
    assert ns.devices[EUI][0].application_id == "app-a" and ns.devices[EUI][1] == APP_KEY
    assert Node.objects.get(pk=node.pk).dev_eui == EUI
    assert TraceEvent.objects.get(kind="node.created").actor == users["manager"]
    assert APP_KEY not in everything_stored()


def test_when_the_network_server_refuses_nothing_is_saved(ns, testbed, users):
    ns.refuse = "ChirpStack already has this device"
    with pytest.raises(ValidationError) as raised:
        create(testbed, users["manager"])
    assert raised.value.message_dict == {"network_server": ["ChirpStack already has this device"]}
    assert not Node.objects.exists() and not TraceEvent.objects.filter(kind="node.created").exists()


def test_when_our_save_fails_the_device_is_removed_from_the_network_server_again(ns, testbed, users, monkeypatch):
    def failing_save(node):
        raise ValidationError({"dev_eui": ["A node with this DevEUI or name already exists."]})

    monkeypatch.setattr(services, "_save_validated", failing_save)
    with pytest.raises(ValidationError):
        create(testbed, users["manager"])
    assert ns.calls == [("create", EUI), ("delete", EUI)] and ns.devices == {}


def test_invalid_fields_are_refused_before_the_network_server_is_asked(ns, testbed, users, nodes):
    with pytest.raises(ValidationError):
        services.create_node(
            testbed=testbed, user=users["manager"], app_key=APP_KEY, name="x", dev_eui=nodes[0].dev_eui
        )
    with pytest.raises(ValidationError) as raised:
        services.create_node(testbed=testbed, user=users["manager"], app_key="123", name="y", dev_eui=EUI)
    assert "app_key" in raised.value.message_dict
    assert ns.calls == []


def test_retiring_removes_the_device_from_the_network_server_and_keeps_the_node(ns, testbed, users):
    node = create(testbed, users["manager"])
    services.retire_node(node, user=users["manager"])
    assert ns.devices == {}
    node.refresh_from_db()
    assert node.retired_at is not None and not node.enabled
    event = TraceEvent.objects.get(kind="node.retired")
    assert event.data["in_network_server"] is True and "history is kept" in event.message


def test_a_device_already_missing_in_the_network_server_is_not_an_error(ns, nodes, users):
    services.retire_node(nodes[0], user=users["manager"])
    assert Node.objects.get(pk=nodes[0].pk).retired_at is not None
    assert "removed from the inventory" in TraceEvent.objects.get(kind="node.retired").message


def test_an_unreachable_network_server_leaves_the_node_in_service(ns, nodes, users):
    ns.away = True
    with pytest.raises(NetworkServerUnavailable):
        services.retire_node(nodes[0], user=users["manager"])
    assert Node.objects.get(dev_eui=nodes[0].dev_eui).retired_at is None


# --- through the API


def test_the_api_creates_in_the_network_server_when_asked_and_never_returns_the_app_key(ns, client_for, users):
    response = client_for(users["manager"]).post(
        "/api/v1/nodes/",
        {
            "testbed": "lab-a",
            "name": "new",
            "dev_eui": "70-B3-D5-7E-D0-00-00-AA",
            "create_in_network_server": True,
            "app_key": APP_KEY.upper(),
        },
    )
    assert response.status_code == 201, response.content
    assert "app_key" not in response.json() and APP_KEY not in response.content.decode().lower()
    assert ns.devices[EUI][1] == APP_KEY
    detail = client_for(users["manager"]).get(f"/api/v1/nodes/{EUI}/")
    assert APP_KEY not in detail.content.decode().lower()


def test_the_api_adds_without_the_network_server_by_default(ns, client_for, users):
    response = client_for(users["manager"]).post("/api/v1/nodes/", {"testbed": "lab-a", "name": "n", "dev_eui": EUI})
    assert response.status_code == 201 and ns.calls == []


def test_the_api_asks_for_the_app_key_only_when_creating(ns, client_for, users):
    client = client_for(users["manager"])
    missing = client.post(
        "/api/v1/nodes/", {"testbed": "lab-a", "name": "n", "dev_eui": EUI, "create_in_network_server": True}
    )
    assert missing.status_code == 400 and "app_key" in missing.json()
    stray = client.post("/api/v1/nodes/", {"testbed": "lab-a", "name": "n", "dev_eui": EUI, "app_key": APP_KEY})
    assert stray.status_code == 400 and "app_key" in stray.json()
    assert APP_KEY not in stray.content.decode().lower()


def test_the_api_reports_a_refusal_as_400_and_an_unreachable_network_server_as_503(ns, client_for, users, nodes):
    client = client_for(users["manager"])
    body = {"testbed": "lab-a", "name": "n", "dev_eui": EUI, "create_in_network_server": True, "app_key": APP_KEY}
    ns.refuse = "ChirpStack refused to create device: invalid device profile"
    refused = client.post("/api/v1/nodes/", body)
    assert refused.status_code == 400 and refused.json() == {"network_server": [ns.refuse]}
    ns.refuse, ns.away = None, True
    assert client.post("/api/v1/nodes/", body).status_code == 503
    assert client.delete(f"/api/v1/nodes/{nodes[0].dev_eui}/").status_code == 503
    assert Node.objects.filter(pk=nodes[0].pk).exists()


def test_the_api_retires_by_dev_eui_from_the_network_server_and_purges_on_request(ns, client_for, users, testbed):
    create(testbed, users["manager"])
    assert client_for(users["manager"]).delete("/api/v1/nodes/70:B3:D5:7E:D0:00:00:AA/").status_code == 204
    assert ns.devices == {} and Node.objects.get(dev_eui=EUI).retired_at is not None
    assert client_for(users["manager"]).delete(f"/api/v1/nodes/{EUI}/?purge=true").status_code == 204
    assert not Node.objects.filter(dev_eui=EUI).exists()


# --- through the admin

NO_INLINE_FORMS = {"configurations-TOTAL_FORMS": "0", "configurations-INITIAL_FORMS": "0"}


def test_the_admin_creates_in_the_network_server_and_never_shows_the_app_key(ns, client, users, testbed):
    client.force_login(users["staff"])
    users["staff"].is_superuser = True
    users["staff"].save()
    add_page = client.get("/admin/nodes/node/add/")
    assert b'name="app_key"' in add_page.content and b'type="password"' in add_page.content
    response = client.post(
        "/admin/nodes/node/add/",
        {
            "testbed": testbed.pk,
            "name": "new",
            "dev_eui": EUI,
            "enabled": "on",
            "create_in_network_server": "on",
            "app_key": APP_KEY,
            "_save": "Save",
            **NO_INLINE_FORMS,
        },
    )
    assert response.status_code == 302, response.context["adminform"].form.errors
    node = Node.objects.get(dev_eui=EUI)
    assert ns.devices[EUI][1] == APP_KEY
    change_page = client.get(f"/admin/nodes/node/{node.pk}/change/")
    assert b"app_key" not in change_page.content and APP_KEY.encode() not in change_page.content


def test_the_admin_shows_a_network_server_refusal_on_the_form(ns, client, users, testbed):
    client.force_login(users["staff"])
    users["staff"].is_superuser = True
    users["staff"].save()
    ns.refuse = "ChirpStack already has this device"
    response = client.post(
        "/admin/nodes/node/add/",
        {
            "testbed": testbed.pk,
            "name": "new",
            "dev_eui": EUI,
            "create_in_network_server": "on",
            "app_key": APP_KEY,
            **NO_INLINE_FORMS,
        },
    )
    assert response.status_code == 200 and b"ChirpStack already has this device" in response.content
    assert APP_KEY.encode() not in response.content
    assert not Node.objects.exists()


# --- against a real gRPC DeviceService


def test_with_chirpstack_the_api_creates_and_deletes_through_grpc(settings, client_for, users):
    service = DeviceService(token="tok")
    server, port = serve(service)
    try:
        settings.NETWORK_SERVER = "chirpstack"
        settings.CHIRPSTACK_API_URL, settings.CHIRPSTACK_API_TOKEN = f"127.0.0.1:{port}", "tok"
        settings.CHIRPSTACK_DEVICE_PROFILE_ID = "dp-1"
        client = client_for(users["manager"])
        response = client.post(
            "/api/v1/nodes/",
            {"testbed": "lab-a", "name": "n", "dev_eui": EUI, "create_in_network_server": True, "app_key": APP_KEY},
        )
        assert response.status_code == 201, response.content
        assert service.keys[EUI].nwk_key == APP_KEY
        assert client.delete(f"/api/v1/nodes/{EUI}/").status_code == 204
        assert EUI not in service.devices and service.calls == ["Create", "CreateKeys", "Delete"]
    finally:
        server.stop(grace=None)
        call_command("check")  # the settings are restored for the next test
