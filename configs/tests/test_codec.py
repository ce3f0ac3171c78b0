"""The payload codec against the golden vectors shared with the firmware, and fuzzed."""

import json
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from configs import codec

VECTORS = json.loads((Path(codec.__file__).parent / "wire_vectors_v1.json").read_text())
DECODERS = {
    "downlink_light_config": codec.decode_light,
    "uplink_config_report": codec.decode_report,
    "uplink_alive": codec.decode_alive,
}
ENCODERS = {
    "downlink_light_config": codec.encode_light,
    "uplink_config_report": codec.encode_report,
    "uplink_alive": codec.encode_alive,
}


def _message(section, value):
    """Build the codec's dataclass from a vector's ``value``."""
    if section == "downlink_light_config":
        kind = value["modulation"]
        if kind == "off":
            return codec.LightOff()
        if kind == "pwm":
            return codec.PwmLight(value["frequency_hz"], value["duty_cycle_pct"])
        return codec.SineLight(value["frequency_hz"], value["amplitude_pct"], value["phase_deg"])
    if section == "uplink_config_report":
        return codec.ConfigReport(
            codec.ReportResult[value["result"].upper()],
            codec.Modulation.from_label(value["modulation"]),
            value["achieved_frequency_mhz"],
            value["duty_or_amplitude_pct"],
            value["phase_deg"],
        )
    return codec.Alive(
        value["battery_mv"],
        value["temperature_cc"],
        codec.Modulation.from_label(value["modulation"]),
        value["uptime_s"],
    )


def _cases(kind):
    return [
        pytest.param(section, case, id=f"{section}: {case['name']}")
        for section in DECODERS
        for case in VECTORS[section][kind]
    ]


def test_the_vectors_cover_every_message_and_every_error():
    for section in DECODERS:
        assert VECTORS[section]["valid"] and VECTORS[section]["invalid"]
    errors = {case["error"] for section in DECODERS for case in VECTORS[section]["invalid"]}
    assert errors == set(VECTORS["errors"])


@pytest.mark.parametrize(("section", "case"), _cases("valid"))
def test_it_decodes_every_valid_vector(section, case):
    assert DECODERS[section](bytes.fromhex(case["hex"])) == _message(section, case["value"])


@pytest.mark.parametrize(("section", "case"), _cases("valid"))
def test_it_encodes_every_valid_vector_to_the_same_bytes(section, case):
    assert ENCODERS[section](_message(section, case["value"])).hex() == case["hex"]


@pytest.mark.parametrize(("section", "case"), _cases("invalid"))
def test_it_rejects_every_invalid_vector_naming_the_field(section, case):
    with pytest.raises(codec.PayloadError) as raised:
        DECODERS[section](bytes.fromhex(case["hex"]))
    assert (raised.value.code, raised.value.field) == (case["error"], case["field"])
    assert case["field"] in str(raised.value)


def test_the_error_codes_match_the_nodes_report_results():
    for code, number in VECTORS["errors"].items():
        assert codec.ReportResult(number).label == code


@pytest.mark.parametrize(
    "light",
    [
        codec.PwmLight(0, 50),
        codec.PwmLight(100, 101),
        codec.SineLight(10_001, 50, 0),
        codec.SineLight(100, 50, 360),
        codec.PwmLight(100.5, 50),
        codec.PwmLight(True, 50),
    ],
)
def test_it_refuses_to_encode_a_light_out_of_range(light):
    with pytest.raises(codec.PayloadError) as raised:
        codec.encode_light(light)
    assert raised.value.code == "out_of_range"


lights = st.one_of(
    st.just(codec.LightOff()),
    st.builds(codec.PwmLight, st.integers(1, 100_000), st.integers(0, 100)),
    st.builds(codec.SineLight, st.integers(1, 10_000), st.integers(0, 100), st.integers(0, 359)),
)
reports = st.builds(
    codec.ConfigReport,
    st.sampled_from(codec.ReportResult),
    st.sampled_from(codec.Modulation),
    st.integers(0, 2**32 - 1),
    st.integers(0, 100),
    st.integers(0, 359),
)
alives = st.builds(
    codec.Alive,
    st.integers(0, 2**16 - 1),
    st.integers(-(2**15), 2**15 - 1),
    st.sampled_from(codec.Modulation),
    st.integers(0, 2**32 - 1),
)


@given(lights)
def test_a_light_survives_encoding_and_decoding(light):
    assert codec.decode_light(codec.encode_light(light)) == light


@given(reports)
def test_a_report_survives_encoding_and_decoding(report):
    assert codec.decode_report(codec.encode_report(report)) == report


@given(alives)
def test_an_alive_message_survives_encoding_and_decoding(alive):
    assert codec.decode_alive(codec.encode_alive(alive)) == alive


@given(st.binary(max_size=64))
def test_random_bytes_raise_nothing_but_the_codecs_error(data):
    for decode in DECODERS.values():
        try:
            decoded = decode(data)
        except codec.PayloadError as exc:
            assert exc.code in VECTORS["errors"]
        else:
            # Whatever decodes must re-encode to exactly the same bytes.
            encode = ENCODERS[next(k for k, v in DECODERS.items() if v is decode)]
            assert encode(decoded) == data
