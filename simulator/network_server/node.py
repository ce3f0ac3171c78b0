"""A virtual node: what the firmware does with a configuration downlink, in Python.

The B-L072Z-LRWAN1 runs its timers from a 32 MHz clock: a PWM of ``f`` Hz is a
16-bit auto-reload period with a prescaler, so the frequency it really generates is
``32 MHz / (prescaler · period)``; a sine is 32 samples a period from a timer-driven
DAC. That achieved frequency, in mHz, is what the node reports on fPort 2. A payload
it cannot use (bad length, unknown modulation, out of range) is answered with the
matching result code, and the node keeps its previous light (docs/wire-protocol.md).
The firmware's host library will replace this class.
"""

from __future__ import annotations

import random
from dataclasses import dataclass, field

from configs import codec

CLOCK_HZ = 32_000_000
SINE_SAMPLES = 32
_RESULTS = {
    "bad_length": codec.ReportResult.BAD_LENGTH,
    "unknown_modulation": codec.ReportResult.UNKNOWN_MODULATION,
    "out_of_range": codec.ReportResult.OUT_OF_RANGE,
}


def timer_frequency_mhz(frequency_hz: int, ticks_per_period: int = 1) -> int:
    """The frequency a 16-bit timer with prescaler really produces for ``frequency_hz``, in mHz."""
    counts = CLOCK_HZ / (frequency_hz * ticks_per_period)
    prescaler = max(1, -(-int(counts) // 65536))
    period = max(1, round(counts / prescaler))
    return round(CLOCK_HZ / (prescaler * period * ticks_per_period) * 1000)


@dataclass
class VirtualNode:
    dev_eui: str
    light: codec.LightConfig = field(default_factory=codec.LightOff)
    battery_mv: int = 3300
    temperature_cc: int = 2400
    uptime_s: int = 0
    rng: random.Random = field(default_factory=random.Random, repr=False)

    def on_downlink(self, fport: int, data: bytes) -> list[tuple[int, bytes]]:
        """The uplinks (fPort, payload) the node sends in answer to a downlink."""
        if fport != codec.DOWNLINK_FPORT:
            return []
        try:
            light = codec.decode_light(data)
        except codec.PayloadError as exc:
            return [(codec.REPORT_FPORT, codec.encode_report(self.report(_RESULTS[exc.code])))]
        self.light = light
        return [(codec.REPORT_FPORT, codec.encode_report(self.report(codec.ReportResult.APPLIED)))]

    def report(self, result: codec.ReportResult) -> codec.ConfigReport:
        light = self.light
        if isinstance(light, codec.PwmLight):
            return codec.ConfigReport(
                result, codec.Modulation.PWM, timer_frequency_mhz(light.frequency_hz), light.duty_cycle_pct, 0
            )
        if isinstance(light, codec.SineLight):
            return codec.ConfigReport(
                result,
                codec.Modulation.SIN,
                timer_frequency_mhz(light.frequency_hz, SINE_SAMPLES),
                light.amplitude_pct,
                light.phase_deg,
            )
        return codec.ConfigReport(result, codec.Modulation.OFF, 0, 0, 0)

    def alive(self, elapsed_s: int) -> bytes:
        """The periodic fPort 1 health message; the battery drains slowly, the temperature wanders."""
        self.uptime_s += elapsed_s
        self.battery_mv = max(2800, self.battery_mv - self.rng.choice((0, 0, 1)))
        self.temperature_cc = min(4000, max(1500, self.temperature_cc + self.rng.randint(-5, 5)))
        return codec.encode_alive(
            codec.Alive(self.battery_mv, self.temperature_cc, self.light.modulation, self.uptime_s)
        )
