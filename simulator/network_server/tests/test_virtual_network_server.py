"""The virtual network server answers downlinks as ChirpStack and a node running the firmware would."""

import base64
import datetime as dt
import json
import time
import uuid

import pytest
from chirpstack_api import integration
from google.protobuf import json_format

from configs import codec
from simulator.network_server.node import VirtualNode, timer_frequency_mhz
from simulator.network_server.server import Settings, VirtualNetworkServer

EUI = "70b3d57ed0000001"


def test_a_pwm_configuration_is_applied_and_reported_with_the_timer_frequency():
    node = VirtualNode(EUI)
    [(port, data)] = node.on_downlink(10, codec.encode_light(codec.PwmLight(1000, 30)))
    report = codec.decode_report(data)
    assert port == 2 and report.result == codec.ReportResult.APPLIED
    assert (report.modulation, report.duty_or_amplitude_pct) == (codec.Modulation.PWM, 30)
    assert report.achieved_frequency_mhz == 1_000_000  # 32 MHz / 32 000 is exact


def test_an_awkward_frequency_is_reported_as_the_timer_really_makes_it():
    # 200 Hz needs a prescaler of 3: 32 MHz / (3 · 53 333) = 200.00125 Hz.
    assert timer_frequency_mhz(200) == 200_001
    assert timer_frequency_mhz(30_001) != 30_001_000  # 32 MHz / 30 001 is not a whole period
    assert timer_frequency_mhz(30_001) == pytest.approx(30_001_000, rel=1e-3)
    assert timer_frequency_mhz(7) == pytest.approx(7_000, rel=1e-4)


@pytest.mark.parametrize(
    ("payload", "result"),
    [
        (bytes([1, 0, 0]), codec.ReportResult.BAD_LENGTH),
        (bytes([9]), codec.ReportResult.UNKNOWN_MODULATION),
        (bytes([1, 0, 0, 0, 100, 101]), codec.ReportResult.OUT_OF_RANGE),
    ],
)
def test_a_payload_the_node_cannot_use_is_answered_with_its_result_and_the_old_light_stays(payload, result):
    node = VirtualNode(EUI, light=codec.SineLight(50, 80, 90))
    [(_, data)] = node.on_downlink(10, payload)
    report = codec.decode_report(data)
    assert report.result == result
    assert (report.modulation, report.duty_or_amplitude_pct, report.phase_deg) == (codec.Modulation.SIN, 80, 90)
    assert node.light == codec.SineLight(50, 80, 90)


def test_the_alive_message_decodes():
    alive = codec.decode_alive(VirtualNode(EUI).alive(60))
    assert alive.uptime_s == 60 and 2800 <= alive.battery_mv <= 3300


@pytest.fixture
def server(monkeypatch):
    events = []
    ns = VirtualNetworkServer("mqtt://127.0.0.1:1", Settings(airtime_scale=0, report_delay_s=0))
    monkeypatch.setattr(ns, "_publish", lambda app, eui, kind, message: events.append((kind, message)))
    ns.start()
    yield ns, events
    ns.stop()


def downlink(data: bytes, item=None, expires_in_s=None):
    command = {
        "id": str(item or uuid.uuid4()),
        "devEui": EUI,
        "confirmed": False,
        "fPort": 10,
        "data": base64.b64encode(data).decode(),
    }
    if expires_in_s is not None:
        expires = dt.datetime.now(dt.UTC) + dt.timedelta(seconds=expires_in_s)
        command["expiresAt"] = expires.isoformat().replace("+00:00", "Z")
    return json.dumps(command).encode()


def wait_for(events, count):
    deadline = time.monotonic() + 2
    while len(events) < count and time.monotonic() < deadline:
        time.sleep(0.01)
    return events


def test_a_downlink_gets_a_txack_with_its_id_then_the_nodes_report(server):
    ns, events = server
    item = uuid.uuid4()
    assert ns.handle_downlink("app", EUI, downlink(codec.encode_light(codec.PwmLight(200, 50)), item)) == "scheduled"
    (kind1, txack), (kind2, up) = wait_for(events, 2)
    assert (kind1, txack.queue_item_id, txack.device_info.dev_eui) == ("txack", str(item), EUI)
    assert kind2 == "up" and up.f_port == 2 and codec.decode_report(up.data).achieved_frequency_mhz == 200_001
    # What goes on the wire is ChirpStack's protobuf JSON.
    assert json.loads(json_format.MessageToJson(txack))["queueItemId"] == str(item)


def test_a_repeated_id_is_one_queue_item(server):
    ns, events = server
    item = uuid.uuid4()
    ns.handle_downlink("app", EUI, downlink(b"\x00", item))
    assert ns.handle_downlink("app", EUI, downlink(b"\x00", item)) == "duplicate"
    assert len(wait_for(events, 2)) == 2


def test_a_payload_too_long_for_the_data_rate_is_discarded_with_chirpstacks_log(server):
    ns, events = server
    item = uuid.uuid4()
    assert ns.handle_downlink("app", EUI, downlink(bytes(52), item)) == "too_large"
    [(kind, log)] = wait_for(events, 1)
    assert kind == "log" and dict(log.context) == {
        "max_payload_size": "51",
        "item_size": "52",
        "queue_item_id": str(item),
    }


@pytest.fixture
def paced(monkeypatch):
    # 1 % of real air time: a one-byte SF12 downlink takes ~10 ms and then the 10 % duty
    # cycle keeps the gateway off the air for ~0.1 s.
    ns = VirtualNetworkServer("mqtt://127.0.0.1:1", Settings(airtime_scale=0.01, enforce_duty_cycle=True))
    events = []
    monkeypatch.setattr(ns, "_publish", lambda app, eui, kind, message: events.append((kind, message)))
    ns.start()
    yield ns, events
    ns.stop()


def test_a_downlink_over_the_gateways_duty_cycle_is_logged_kept_and_sent_when_it_may(paced):
    ns, events = paced
    first, second = uuid.uuid4(), uuid.uuid4()
    assert ns.handle_downlink("app", EUI, downlink(b"\x00", first)) == "scheduled"
    assert ns.handle_downlink("app", EUI, downlink(b"\x00", second, expires_in_s=60)) == "duty_cycle"
    wait_for(events, 5)
    kinds = [(kind, getattr(message, "queue_item_id", getattr(message, "description", ""))) for kind, message in events]
    assert ("log", "DUTY_CYCLE_OVERFLOW") in kinds
    assert [item for kind, item in kinds if kind == "txack"] == [str(first), str(second)]
    assert [kind for kind, _ in events].count("up") == 2


def test_a_kept_downlink_that_expires_before_the_gateway_may_send_it_is_dropped_with_an_expired_log(paced):
    ns, events = paced
    late = uuid.uuid4()
    assert ns.handle_downlink("app", EUI, downlink(b"\x00")) == "scheduled"
    assert ns.handle_downlink("app", EUI, downlink(b"\x00", late, expires_in_s=0.02)) == "duty_cycle"
    wait_for(events, 4)
    expired = [message for kind, message in events if kind == "log" and message.code == integration.LogCode.EXPIRED]
    assert [dict(message.context) for message in expired] == [{"queue_item_id": str(late)}]
    assert str(late) not in [message.queue_item_id for kind, message in events if kind == "txack"]


def test_malformed_downlinks_are_ignored(server):
    ns, events = server
    assert ns.handle_downlink("app", EUI, b"{nope") == "malformed"
    assert ns.handle_downlink("app", EUI, b'{"id": "x", "fPort": 10}') == "malformed"
    assert ns.handle_downlink("app", "0000000000000002", downlink(b"\x00")) == "malformed"


def test_a_device_deleted_in_the_registry_gets_no_answer_and_one_created_again_does():
    ns = VirtualNetworkServer("mqtt://127.0.0.1:1", Settings(airtime_scale=0, report_delay_s=0), {EUI: "app"})
    body = {"id": str(uuid.uuid4()), "fPort": 10, "data": base64.b64encode(b"\x01\x03\xe8\x32").decode()}
    assert ns.handle_device(EUI, b"") == "deleted"
    assert EUI not in ns.applications
    assert ns.handle_downlink("app", EUI, json.dumps(body).encode()) == "unknown_device"
    assert ns.handle_device(EUI, b'{"application_id": "app"}') == "created"
    assert ns.handle_downlink("app", EUI, json.dumps(body).encode()) == "scheduled"
    assert ns.handle_device(EUI, b"not json") == "malformed"
