"""Network-server adapters: ChirpStack's and The Things Stack's formats, and their device APIs."""

import base64
import datetime as dt
import json
import threading
import uuid
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import pytest
from chirpstack_api import integration
from google.protobuf import json_format

from nodes.network_servers import (
    Device,
    DeviceRefused,
    EventKind,
    MalformedEvent,
    NetworkServerUnavailable,
    NotConfigured,
    get_network_server,
    normalize_app_key,
)
from nodes.network_servers.chirpstack import ChirpStack
from nodes.network_servers.tts import TheThingsStack
from nodes.network_servers.virtual import VirtualNetworkServer
from nodes.tests.chirpstack_grpc import DeviceService, serve

EUI = "70b3d57ed0000001"
APP = "17c82e96-be03-4f38-aef3-f83d48582d97"
APP_KEY = "2b7e151628aed2a6abf7158809cf4f3c"
TOPIC = f"application/{APP}/device/{EUI}/event"
chirpstack = ChirpStack(api_url="127.0.0.1:1", token="unused")


def event_json(message) -> bytes:
    message.device_info.CopyFrom(integration.DeviceInfo(application_id=APP, dev_eui=EUI, device_name="n1"))
    return json_format.MessageToJson(message).encode()


# --- ChirpStack formats


def test_the_chirpstack_downlink_is_the_documented_json_on_the_devices_command_topic():
    downlink_id = uuid.uuid4()
    topic, message = chirpstack.downlink(APP, EUI, downlink_id, 10, bytes.fromhex("01000000c832"))
    assert topic == f"application/{APP}/device/{EUI}/command/down"
    assert json.loads(message) == {
        "id": str(downlink_id),
        "devEui": EUI,
        "confirmed": False,
        "fPort": 10,
        "data": base64.b64encode(bytes.fromhex("01000000c832")).decode(),
    }
    assert chirpstack.event_filters(APP) == [f"application/{APP}/device/+/event/+"]


def test_a_chirpstack_downlink_carries_its_expiry_as_an_rfc3339_timestamp():
    expires = dt.datetime(2026, 12, 21, 23, 0, 5, 250000, tzinfo=dt.timezone(dt.timedelta(hours=1)))
    _, message = chirpstack.downlink(APP, EUI, uuid.uuid4(), 10, b"\x00", expires_at=expires)
    assert json.loads(message)["expiresAt"] == "2026-12-21T22:00:05.250000Z"
    command = json_format.Parse(message, integration.DownlinkCommand())
    assert command.expires_at.ToDatetime(tzinfo=dt.UTC) == expires


def test_an_uplink_event_is_read_with_the_chirpstack_api_messages():
    payload = event_json(
        integration.UplinkEvent(
            deduplication_id="3ac7e3c4-4401-4b8d-9386-a5c902f9202d",
            f_cnt=4,
            f_port=2,
            data=b"\x00\x01",
            dev_addr="00189440",
        )
    )
    event = chirpstack.parse_event(f"{TOPIC}/up", payload)
    assert (event.kind, event.dev_eui, event.application_id) == (EventKind.UP, EUI, APP)
    assert (event.fport, event.data, event.fcnt) == (2, b"\x00\x01", 4)
    assert event.event_id == "3ac7e3c4-4401-4b8d-9386-a5c902f9202d"


def test_fields_a_newer_chirpstack_adds_are_ignored_and_omitted_defaults_read_as_defaults():
    payload = json.dumps(
        {
            "deduplicationId": "d1",
            "time": "2024-01-01T10:00:00.5+00:00",
            "deviceInfo": {"devEui": EUI.upper()},
            "fPort": 1,
            "data": "AQI=",
            "someFieldFromTheFuture": {"x": 1},
            "rxInfo": [{"gatewayId": "00", "new": 3}],
        }
    ).encode()
    event = chirpstack.parse_event(f"{TOPIC}/up", payload)
    assert event.fcnt == 0 and event.fport == 1 and event.data == b"\x01\x02"
    assert event.time.isoformat() == "2024-01-01T10:00:00.500000+00:00"
    # fPort 0 and empty data are omitted by ChirpStack; they are defaults, not errors.
    assert chirpstack.parse_event(f"{TOPIC}/up", b"{}").fport == 0


def test_txack_ack_and_log_events_carry_our_downlink_id():
    downlink_id = uuid.uuid4()
    txack = chirpstack.parse_event(
        f"{TOPIC}/txack", event_json(integration.TxAckEvent(queue_item_id=str(downlink_id), f_cnt_down=3))
    )
    assert (txack.kind, txack.downlink_id) == (EventKind.TXACK, downlink_id)
    ack = chirpstack.parse_event(f"{TOPIC}/ack", event_json(integration.AckEvent(queue_item_id=str(downlink_id))))
    assert (ack.kind, ack.acknowledged) == (EventKind.ACK, False)
    log = chirpstack.parse_event(
        f"{TOPIC}/log",
        event_json(
            integration.LogEvent(
                level=integration.LogLevel.ERROR,
                code=integration.LogCode.DOWNLINK_PAYLOAD_SIZE,
                description="Device queue-item discarded because it exceeds the max. payload size",
                context={"max_payload_size": "51", "item_size": "60", "queue_item_id": str(downlink_id)},
            )
        ),
    )
    assert (log.kind, log.code, log.level, log.downlink_id) == (
        EventKind.LOG,
        "DOWNLINK_PAYLOAD_SIZE",
        "ERROR",
        downlink_id,
    )
    assert log.context["item_size"] == "60"


def test_a_log_event_without_a_level_is_info_and_join_and_status_events_are_read():
    log = chirpstack.parse_event(f"{TOPIC}/log", b'{"code": "UPLINK_F_CNT_RETRANSMISSION"}')
    assert (log.level, log.code, log.downlink_id) == ("INFO", "UPLINK_F_CNT_RETRANSMISSION", None)
    join = chirpstack.parse_event(f"{TOPIC}/join", event_json(integration.JoinEvent(dev_addr="01020304")))
    assert (join.kind, join.dev_addr) == (EventKind.JOIN, "01020304")
    status = chirpstack.parse_event(f"{TOPIC}/status", event_json(integration.StatusEvent(margin=7, battery_level=80)))
    assert status.context["margin"] == "7" and status.context["battery_level"] == "80"


def test_topics_that_are_not_events_we_read_are_ignored():
    assert chirpstack.parse_event(f"{TOPIC}/location", b"{}") is None
    assert chirpstack.parse_event(f"application/{APP}/device/{EUI}/command/down", b"{}") is None
    assert chirpstack.parse_event("something/else", b"{}") is None


@pytest.mark.parametrize(
    ("kind", "payload", "message"),
    [
        ("up", b"{not json", "not a ChirpStack up event"),
        ("up", b'{"data": "***"}', "not a ChirpStack up event"),
        ("up", b"\xff\xfe", "not a ChirpStack up event"),
        ("up", b"[1, 2]", "not a ChirpStack up event"),
        ("up", b'{"fPort": "two"}', "not a ChirpStack up event"),
        ("up", json.dumps({"deviceInfo": {"devEui": "0101010101010101"}}).encode(), "differs from the topic"),
        ("up", json.dumps({"deviceInfo": {"applicationId": "other"}}).encode(), "differs from the topic"),
        ("txack", b"{}", "txack without a queueItemId"),
        ("txack", b'{"queueItemId": "not-a-uuid"}', "is not a UUID"),
    ],
)
def test_malformed_events_raise_with_what_is_wrong_and_which_device(kind, payload, message):
    with pytest.raises(MalformedEvent, match=message) as raised:
        chirpstack.parse_event(f"{TOPIC}/{kind}", payload)
    assert raised.value.dev_eui == EUI and raised.value.application_id == APP


def test_the_virtual_network_server_uses_the_testbed_slug_when_it_has_no_application(testbed):
    virtual = VirtualNetworkServer()
    assert virtual.application_id(testbed) == "app-a"
    testbed.application_id = ""
    assert virtual.application_id(testbed) == "lab-a"
    with pytest.raises(NotConfigured, match="no network-server application id"):
        chirpstack.application_id(testbed)


def test_the_deployment_chooses_its_adapter_by_setting(settings):
    settings.NETWORK_SERVER = "virtual"
    assert get_network_server().name == "virtual"
    settings.NETWORK_SERVER = "tts"
    settings.TTS_API_URL, settings.TTS_API_KEY = "https://eu1.cloud.thethings.network", "NNSXS.key"
    assert isinstance(get_network_server(), TheThingsStack)


def test_an_app_key_is_normalised_and_a_bad_one_is_refused_without_echoing_it():
    assert normalize_app_key("2B:7E:15:16:28:AE:D2:A6:AB:F7:15:88:09:CF:4F:3C") == APP_KEY
    with pytest.raises(ValueError) as raised:
        normalize_app_key("secret-but-wrong")
    assert "secret" not in str(raised.value)


# --- ChirpStack's gRPC DeviceService, against a real local gRPC server


@pytest.fixture
def device_service():
    service = DeviceService(token="tok-123")
    server, port = serve(service)
    yield service, ChirpStack(api_url=f"127.0.0.1:{port}", token="tok-123", device_profile_id="dp-1", timeout_s=5)
    server.stop(grace=None)


def test_create_sends_the_device_then_the_app_key_in_nwk_key(device_service):
    service, adapter = device_service
    adapter.create_device(Device(APP, EUI, "node-1", join_eui="0000000000000001"), APP_KEY)
    assert service.calls == ["Create", "CreateKeys"]
    device = service.devices[EUI]
    assert (device.name, device.application_id, device.device_profile_id, device.join_eui) == (
        "node-1",
        APP,
        "dp-1",
        "0000000000000001",
    )
    assert service.keys[EUI].nwk_key == APP_KEY and service.keys[EUI].app_key == ""
    assert adapter.get_device(APP, EUI)["name"] == "node-1"


def test_a_device_chirpstack_already_has_is_refused_with_its_reason(device_service):
    _, adapter = device_service
    adapter.create_device(Device(APP, EUI, "node-1"), APP_KEY)
    with pytest.raises(DeviceRefused, match="already has this device.*Object already exists"):
        adapter.create_device(Device(APP, EUI, "node-1"), APP_KEY)


def test_refused_keys_remove_the_half_created_device_again(device_service):
    service, adapter = device_service
    service.refuse_keys = True
    with pytest.raises(DeviceRefused, match="invalid nwk_key"):
        adapter.create_device(Device(APP, EUI, "node-1"), APP_KEY)
    assert service.calls == ["Create", "CreateKeys", "Delete"]
    assert EUI not in service.devices


def test_a_wrong_token_is_refused_readably(device_service):
    service, _ = device_service
    wrong = ChirpStack(api_url=device_service[1].api_url, token="nope", device_profile_id="dp-1")
    with pytest.raises(DeviceRefused, match="refused the API token.*invalid token"):
        wrong.create_device(Device(APP, EUI, "node-1"), APP_KEY)
    assert service.devices == {}


def test_deleting_a_device_chirpstack_does_not_have_is_not_an_error(device_service):
    service, adapter = device_service
    adapter.create_device(Device(APP, EUI, "node-1"), APP_KEY)
    assert adapter.delete_device(APP, EUI) is True
    assert adapter.delete_device(APP, EUI) is False
    assert adapter.get_device(APP, EUI) is None


def test_an_unreachable_chirpstack_is_unavailable_not_refused():
    adapter = ChirpStack(api_url="127.0.0.1:1", token="t", device_profile_id="dp", timeout_s=1)
    with pytest.raises(NetworkServerUnavailable, match="did not answer"):
        adapter.delete_device(APP, EUI)


def test_create_needs_a_device_profile():
    with pytest.raises(NotConfigured, match="CHIRPSTACK_DEVICE_PROFILE_ID"):
        ChirpStack(api_url="127.0.0.1:1", token="t").create_device(Device(APP, EUI, "n"), APP_KEY)


# --- The Things Stack


tts = TheThingsStack(api_url="http://127.0.0.1:1", api_key="NNSXS.key")
TTS_APP = "vlp-lab@ttn"


def test_the_tts_downlink_is_pushed_with_our_id_as_a_correlation_id():
    downlink_id = uuid.uuid4()
    topic, message = tts.downlink(TTS_APP, EUI, downlink_id, 10, b"\x00")
    assert topic == f"v3/{TTS_APP}/devices/eui-{EUI}/down/push"
    assert json.loads(message) == {
        "downlinks": [
            {
                "f_port": 10,
                "frm_payload": "AA==",
                "priority": "NORMAL",
                "correlation_ids": [f"vlp:downlink:{downlink_id}"],
            }
        ]
    }


def test_tts_uplinks_and_downlink_events_are_read():
    ids = {"device_id": f"eui-{EUI}", "dev_eui": EUI.upper(), "application_ids": {"application_id": "vlp-lab"}}
    up = tts.parse_event(
        f"v3/{TTS_APP}/devices/eui-{EUI}/up",
        json.dumps(
            {
                "end_device_ids": ids,
                "correlation_ids": ["as:up:01H5KE4Q5M2JD5YHWTFBR7R2Y7"],
                "received_at": "2023-07-18T02:44:18.227100018Z",
                "uplink_message": {"f_port": 2, "f_cnt": 9, "frm_payload": "AAE=", "rx_metadata": [{}]},
            }
        ).encode(),
    )
    assert (up.kind, up.dev_eui, up.fport, up.data, up.event_id) == (
        EventKind.UP,
        EUI,
        2,
        b"\x00\x01",
        "as:up:01H5KE4Q5M2JD5YHWTFBR7R2Y7",
    )
    assert up.time.isoformat() == "2023-07-18T02:44:18.227100+00:00"
    downlink_id = uuid.uuid4()
    sent = tts.parse_event(
        f"v3/{TTS_APP}/devices/eui-{EUI}/down/sent",
        json.dumps(
            {
                "end_device_ids": ids,
                "downlink_sent": {"f_port": 10, "correlation_ids": ["as:downlink:01H", f"vlp:downlink:{downlink_id}"]},
            }
        ).encode(),
    )
    assert (sent.kind, sent.downlink_id) == (EventKind.TXACK, downlink_id)
    failed = tts.parse_event(
        f"v3/{TTS_APP}/devices/eui-{EUI}/down/failed",
        json.dumps(
            {
                "end_device_ids": ids,
                "downlink_failed": {
                    "downlink": {"correlation_ids": [f"vlp:downlink:{downlink_id}"]},
                    "error": {
                        "namespace": "pkg/networkserver",
                        "name": "application_downlink_too_long",
                        "message_format": "application downlink payload too long",
                    },
                },
            }
        ).encode(),
    )
    assert (failed.kind, failed.code, failed.downlink_id) == (
        EventKind.LOG,
        "APPLICATION_DOWNLINK_TOO_LONG",
        downlink_id,
    )
    assert failed.description == "application downlink payload too long"


def tts_event(kind: str, body: dict):
    ids = {"device_id": f"eui-{EUI}", "dev_eui": EUI.upper(), "application_ids": {"application_id": "vlp-lab"}}
    return tts.parse_event(
        f"v3/{TTS_APP}/devices/eui-{EUI}/{kind}", json.dumps({"end_device_ids": ids, **body}).encode()
    )


def test_tts_down_queued_confirms_our_push_and_a_queued_downlink_of_someone_else_is_ignored():
    downlink_id = uuid.uuid4()
    queued = tts_event("down/queued", {"downlink_queued": {"correlation_ids": [f"vlp:downlink:{downlink_id}"]}})
    assert (queued.kind, queued.downlink_id) == (EventKind.QUEUED, downlink_id)
    assert tts_event("down/queued", {"downlink_queued": {"correlation_ids": ["as:downlink:01H"]}}) is None


def test_a_tts_console_simulated_uplink_is_marked_simulated():
    up = {"uplink_message": {"f_port": 2, "f_cnt": 1, "frm_payload": "AAE="}}
    assert tts_event("up", {**up, "simulated": True}).simulated is True
    assert tts_event("up", up).simulated is False


def test_a_chirpstack_topic_of_a_kind_only_another_server_has_is_not_an_event():
    assert chirpstack.parse_event(f"application/{APP}/device/{EUI}/event/queued", b"{}") is None


@pytest.mark.parametrize(
    "payload",
    [
        b"nope",
        b"[]",
        b'{"end_device_ids": {"dev_eui": "xyz"}}',
        b'{"end_device_ids": {"dev_eui": "70B3D57ED0000001"}, "uplink_message": {"frm_payload": "!!"}}',
        b'{"end_device_ids": {"dev_eui": "70B3D57ED0000001"}}',
    ],
)
def test_malformed_tts_messages_raise(payload):
    with pytest.raises(MalformedEvent):
        tts.parse_event(f"v3/{TTS_APP}/devices/eui-{EUI}/up", payload)


class _Recorder(BaseHTTPRequestHandler):
    def _answer(self):
        length = int(self.headers.get("Content-Length") or 0)
        body = json.loads(self.rfile.read(length)) if length else None
        self.server.requests.append((self.command, self.path, body, self.headers.get("Authorization")))
        status = self.server.statuses.get((self.command, self.path.split("/api/v3/")[1].split("/")[0]), 200)
        self.send_response(status)
        self.send_header("Content-Type", "application/json")
        payload = json.dumps({"message": "error:pkg/x:denied (not allowed)"} if status >= 400 else {}).encode()
        self.send_header("Content-Length", str(len(payload)))
        self.end_headers()
        self.wfile.write(payload)

    do_GET = do_POST = do_PUT = do_DELETE = _answer

    def log_message(self, *args):
        pass


@pytest.fixture
def tts_api():
    server = ThreadingHTTPServer(("127.0.0.1", 0), _Recorder)
    server.requests, server.statuses = [], {}
    threading.Thread(target=server.serve_forever, daemon=True).start()
    yield server, TheThingsStack(api_url=f"http://127.0.0.1:{server.server_port}", api_key="NNSXS.key", timeout_s=5)
    server.shutdown()


def test_tts_creates_in_identity_join_network_and_application_servers_in_that_order(tts_api):
    server, adapter = tts_api
    adapter.create_device(Device(TTS_APP, EUI, "node-1"), APP_KEY)
    calls = [(method, path) for method, path, _, _ in server.requests]
    base = f"applications/vlp-lab/devices/eui-{EUI}"
    assert calls == [
        ("POST", "/api/v3/applications/vlp-lab/devices"),
        ("PUT", f"/api/v3/js/{base}"),
        ("PUT", f"/api/v3/ns/{base}"),
        ("PUT", f"/api/v3/as/{base}"),
    ]
    assert all(auth == "Bearer NNSXS.key" for *_, auth in server.requests)
    assert server.requests[1][2]["end_device"]["root_keys"]["app_key"]["key"] == APP_KEY.upper()
    assert server.requests[2][2]["end_device"]["supports_class_c"] is True
    # CreateEndDeviceRequest has no field mask; a device without a JoinEUI gets LoRaWAN 1.0.x's zeros.
    assert "field_mask" not in server.requests[0][2]
    assert {body["end_device"]["ids"]["join_eui"] for _, _, body, _ in server.requests} == {"0000000000000000"}


def test_a_tts_refusal_midway_undoes_the_steps_done(tts_api):
    server, adapter = tts_api
    server.statuses[("PUT", "ns")] = 403
    with pytest.raises(DeviceRefused, match="Network Server: HTTP 403 error:pkg/x:denied"):
        adapter.create_device(Device(TTS_APP, EUI, "node-1"), APP_KEY)
    calls = [(method, path.split("/api/v3/")[1].split("/")[0]) for method, path, _, _ in server.requests]
    assert calls == [
        ("POST", "applications"),
        ("PUT", "js"),
        ("PUT", "ns"),
        ("DELETE", "js"),
        ("DELETE", "applications"),
    ]


def test_tts_deletes_in_reverse_order_and_a_missing_device_is_not_an_error(tts_api):
    server, adapter = tts_api
    assert adapter.delete_device(TTS_APP, EUI) is True
    assert [path.split("/api/v3/")[1].split("/")[0] for _, path, _, _ in server.requests] == [
        "as",
        "ns",
        "js",
        "applications",
    ]
    server.statuses.update({("DELETE", k): 404 for k in ("as", "ns", "js", "applications")})
    assert adapter.delete_device(TTS_APP, EUI) is False


def test_an_unreachable_tts_is_unavailable():
    with pytest.raises(NetworkServerUnavailable):
        TheThingsStack(api_url="http://127.0.0.1:1", api_key="k", timeout_s=1).delete_device(TTS_APP, EUI)
