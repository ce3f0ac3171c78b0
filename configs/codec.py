"""Wire protocol v1: the payload bytes between the platform and the node firmware.

``docs/wire-protocol.md`` describes the contract; ``wire_vectors_v1.json`` beside
this module holds golden examples that this codec and the firmware's parser
both pass. All integers are big-endian. Every malformed input raises
``PayloadError`` with a ``code`` that matches the node's report result
(bad_length → 1, unknown_modulation → 2, out_of_range → 3) and the ``field``
that failed — never an IndexError, struct.error or anything else.

This module is pure Python (no Django) so the simulator and tools can use it.
"""

from __future__ import annotations

import enum
import struct
from dataclasses import dataclass

DOWNLINK_FPORT = 10
ALIVE_FPORT = 1
REPORT_FPORT = 2

PWM_FREQUENCY_HZ = (1, 100_000)
SINE_FREQUENCY_HZ = (1, 10_000)
PERCENT = (0, 100)
PHASE_DEG = (0, 359)

_PWM = struct.Struct(">BIB")  # modulation, frequency Hz, duty %
_SINE = struct.Struct(">BIBH")  # modulation, frequency Hz, amplitude %, phase °
_REPORT = struct.Struct(">BBIBH")  # result, modulation, achieved mHz, duty/amplitude %, phase °
_ALIVE = struct.Struct(">HhBI")  # battery mV, temperature 0.01 °C, modulation, uptime s


class Modulation(enum.IntEnum):
    """The modulation byte; ``name.lower()`` is the platform's spelling (off, pwm, sin)."""

    OFF = 0
    PWM = 1
    SIN = 2

    @property
    def label(self) -> str:
        return self.name.lower()

    @classmethod
    def from_label(cls, label: str) -> Modulation:
        try:
            return cls[label.upper()]
        except KeyError:
            raise PayloadError("unknown_modulation", "modulation", f"unknown modulation {label!r}") from None


class ReportResult(enum.IntEnum):
    """What the node did with a downlink (fPort 2, first byte)."""

    APPLIED = 0
    BAD_LENGTH = 1
    UNKNOWN_MODULATION = 2
    OUT_OF_RANGE = 3

    @property
    def label(self) -> str:
        return self.name.lower()


class PayloadError(ValueError):
    """A payload that is not valid wire protocol v1.

    ``code`` is one of ``bad_length``, ``unknown_modulation``, ``out_of_range``;
    ``field`` names the first field that failed (``length`` for a length error).
    """

    def __init__(self, code: str, field: str, message: str):
        super().__init__(f"{field}: {message}")
        self.code = code
        self.field = field
        self.detail = message


@dataclass(frozen=True)
class LightOff:
    """The LED is switched off."""

    modulation = Modulation.OFF


@dataclass(frozen=True)
class PwmLight:
    frequency_hz: int
    duty_cycle_pct: int
    modulation = Modulation.PWM


@dataclass(frozen=True)
class SineLight:
    frequency_hz: int
    amplitude_pct: int
    phase_deg: int = 0
    modulation = Modulation.SIN


LightConfig = LightOff | PwmLight | SineLight


@dataclass(frozen=True)
class ConfigReport:
    """fPort 2: the node's answer to a downlink, with the light it now shows."""

    result: ReportResult
    modulation: Modulation
    achieved_frequency_mhz: int
    duty_or_amplitude_pct: int
    phase_deg: int

    @property
    def achieved_frequency_hz(self) -> float:
        return self.achieved_frequency_mhz / 1000


@dataclass(frozen=True)
class Alive:
    """fPort 1: the node's periodic health message."""

    battery_mv: int
    temperature_cc: int  # hundredths of a degree Celsius
    modulation: Modulation
    uptime_s: int

    @property
    def temperature_c(self) -> float:
        return self.temperature_cc / 100


# --- checks shared by encoders and decoders


def _check_range(field: str, value: int, bounds: tuple[int, int], unit: str = "") -> None:
    low, high = bounds
    if isinstance(value, bool) or not isinstance(value, int):
        raise PayloadError("out_of_range", field, f"must be an integer, not {value!r}")
    if not low <= value <= high:
        raise PayloadError("out_of_range", field, f"{value}{unit} is outside {low}–{high}{unit}")


def _check_length(data: bytes, expected: int, what: str) -> None:
    if len(data) != expected:
        raise PayloadError("bad_length", "length", f"{what} must be {expected} bytes, got {len(data)}")


def _modulation(code: int, field: str = "modulation") -> Modulation:
    try:
        return Modulation(code)
    except ValueError:
        raise PayloadError("unknown_modulation", field, f"unknown modulation code {code}") from None


def validate_light(light: LightConfig) -> None:
    """Raise ``PayloadError`` if the light's parameters are outside the protocol's ranges."""
    if isinstance(light, PwmLight):
        _check_range("frequency_hz", light.frequency_hz, PWM_FREQUENCY_HZ, " Hz")
        _check_range("duty_cycle_pct", light.duty_cycle_pct, PERCENT, " %")
    elif isinstance(light, SineLight):
        _check_range("frequency_hz", light.frequency_hz, SINE_FREQUENCY_HZ, " Hz")
        _check_range("amplitude_pct", light.amplitude_pct, PERCENT, " %")
        _check_range("phase_deg", light.phase_deg, PHASE_DEG, "°")
    elif not isinstance(light, LightOff):
        raise PayloadError("unknown_modulation", "modulation", f"not a light configuration: {light!r}")


# --- downlink, fPort 10


def encode_light(light: LightConfig) -> bytes:
    """The fPort 10 payload for ``light``."""
    validate_light(light)
    if isinstance(light, PwmLight):
        return _PWM.pack(Modulation.PWM, light.frequency_hz, light.duty_cycle_pct)
    if isinstance(light, SineLight):
        return _SINE.pack(Modulation.SIN, light.frequency_hz, light.amplitude_pct, light.phase_deg)
    return bytes([Modulation.OFF])


def decode_light(data: bytes) -> LightConfig:
    """Parse an fPort 10 payload, checking length before reading and ranges after."""
    data = bytes(data)
    if not data:
        raise PayloadError("bad_length", "length", "an empty payload carries no modulation")
    modulation = _modulation(data[0])
    if modulation is Modulation.OFF:
        _check_length(data, 1, "an off configuration")
        return LightOff()
    if modulation is Modulation.PWM:
        _check_length(data, _PWM.size, "a PWM configuration")
        _, frequency, duty = _PWM.unpack(data)
        light: LightConfig = PwmLight(frequency, duty)
    else:
        _check_length(data, _SINE.size, "a sine configuration")
        _, frequency, amplitude, phase = _SINE.unpack(data)
        light = SineLight(frequency, amplitude, phase)
    validate_light(light)
    return light


# --- uplink, fPort 2


def encode_report(report: ConfigReport) -> bytes:
    _check_range("result", int(report.result), (0, 3))
    _modulation(int(report.modulation))
    _check_range("achieved_frequency_mhz", report.achieved_frequency_mhz, (0, 0xFFFFFFFF), " mHz")
    _check_range("duty_or_amplitude_pct", report.duty_or_amplitude_pct, PERCENT, " %")
    _check_range("phase_deg", report.phase_deg, PHASE_DEG, "°")
    return _REPORT.pack(
        report.result, report.modulation, report.achieved_frequency_mhz, report.duty_or_amplitude_pct, report.phase_deg
    )


def decode_report(data: bytes) -> ConfigReport:
    data = bytes(data)
    _check_length(data, _REPORT.size, "a configuration report")
    result, modulation, mhz, level, phase = _REPORT.unpack(data)
    _check_range("result", result, (0, 3))
    mod = _modulation(modulation)
    _check_range("duty_or_amplitude_pct", level, PERCENT, " %")
    _check_range("phase_deg", phase, PHASE_DEG, "°")
    return ConfigReport(ReportResult(result), mod, mhz, level, phase)


# --- uplink, fPort 1


def encode_alive(alive: Alive) -> bytes:
    _check_range("battery_mv", alive.battery_mv, (0, 0xFFFF), " mV")
    _check_range("temperature_cc", alive.temperature_cc, (-0x8000, 0x7FFF))
    _modulation(int(alive.modulation))
    _check_range("uptime_s", alive.uptime_s, (0, 0xFFFFFFFF), " s")
    return _ALIVE.pack(alive.battery_mv, alive.temperature_cc, alive.modulation, alive.uptime_s)


def decode_alive(data: bytes) -> Alive:
    data = bytes(data)
    _check_length(data, _ALIVE.size, "an alive message")
    battery, temperature, modulation, uptime = _ALIVE.unpack(data)
    return Alive(battery, temperature, _modulation(modulation), uptime)
