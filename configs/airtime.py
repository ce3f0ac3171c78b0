"""LoRa time on air and the downlink data rates of the LoRaWAN regions.

Time on air follows Semtech's formula (SX1276 datasheet §4.1.1.7, AN1200.13):

    Tsym      = 2^SF / BW
    Tpreamble = (n_preamble + 4.25) · Tsym
    n_payload = 8 + max(ceil((8·PL − 4·SF + 28 + 16·CRC − 20·IH) / (4·(SF − 2·DE))) · (CR + 4), 0)
    T         = Tpreamble + n_payload · Tsym

with PL the PHY payload in bytes, CRC = 1 when the payload CRC is on (uplinks; LoRaWAN
downlinks have none), IH = 1 for an implicit header (LoRaWAN always uses explicit),
DE = 1 when low-data-rate optimisation is on (mandated for SF11 and SF12 at 125 kHz)
and CR = 1…4 for coding rates 4/5…4/8.

A LoRaWAN frame adds 13 bytes to the application payload (MHDR 1, DevAddr 4, FCtrl 1,
FCnt 2, FPort 1, MIC 4) when it carries no MAC commands.

Pure Python: the simulator uses it too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

LORAWAN_OVERHEAD_BYTES = 13


def time_on_air_ms(
    phy_payload_bytes: int,
    spreading_factor: int,
    bandwidth_hz: int = 125_000,
    *,
    coding_rate: int = 1,
    preamble_symbols: int = 8,
    explicit_header: bool = True,
    crc: bool = True,
    low_data_rate_optimize: bool | None = None,
) -> float:
    """Time on air of one LoRa frame, in milliseconds.

    ``coding_rate`` is 1 for 4/5 up to 4 for 4/8; ``low_data_rate_optimize`` defaults to
    what LoRaWAN mandates (on for symbols longer than 16 ms: SF11/SF12 at 125 kHz).
    """
    if not 6 <= spreading_factor <= 12:
        raise ValueError(f"spreading factor must be 6–12, not {spreading_factor}")
    if not 1 <= coding_rate <= 4:
        raise ValueError(f"coding rate must be 1–4 (4/5–4/8), not {coding_rate}")
    if phy_payload_bytes < 0:
        raise ValueError(f"payload length must not be negative, not {phy_payload_bytes}")
    symbol_ms = (2**spreading_factor) / bandwidth_hz * 1000
    if low_data_rate_optimize is None:
        low_data_rate_optimize = symbol_ms > 16
    de = 1 if low_data_rate_optimize else 0
    ih = 0 if explicit_header else 1
    numerator = 8 * phy_payload_bytes - 4 * spreading_factor + 28 + 16 * int(crc) - 20 * ih
    payload_symbols = 8 + max(math.ceil(numerator / (4 * (spreading_factor - 2 * de))) * (coding_rate + 4), 0)
    return (preamble_symbols + 4.25) * symbol_ms + payload_symbols * symbol_ms


@dataclass(frozen=True)
class DataRate:
    """A LoRa downlink data rate of a region, with the largest application payload it carries."""

    index: int
    spreading_factor: int
    bandwidth_hz: int
    max_payload_bytes: int

    def __str__(self) -> str:
        return f"DR{self.index} (SF{self.spreading_factor}/{self.bandwidth_hz // 1000} kHz)"

    def downlink_airtime_ms(self, app_payload_bytes: int) -> float:
        """Time on air of a downlink carrying ``app_payload_bytes`` (no CRC on downlinks)."""
        return time_on_air_ms(
            app_payload_bytes + LORAWAN_OVERHEAD_BYTES, self.spreading_factor, self.bandwidth_hz, crc=False
        )


@dataclass(frozen=True)
class Region:
    """What the platform needs of a regional parameter set: its downlink data rates and RX2."""

    name: str
    data_rates: dict[int, DataRate]
    rx2_frequency_mhz: float
    rx2_duty_cycle: float  # fraction of time a gateway may transmit on RX2; 1.0 = no duty-cycle rule

    def data_rate(self, index: int) -> DataRate:
        try:
            return self.data_rates[index]
        except KeyError:
            known = ", ".join(f"DR{i}" for i in sorted(self.data_rates))
            raise ValueError(f"DR{index} is not a LoRa downlink data rate of {self.name} ({known})") from None


def _eu_like(name: str, rx2_mhz: float, duty: float, *, sf7_250: bool = True) -> Region:
    # RP002: DR0–5 = SF12…SF7 at 125 kHz; application payload 51/51/51/115/242/242.
    rates = {dr: DataRate(dr, 12 - dr, 125_000, 51 if dr <= 2 else 115 if dr == 3 else 242) for dr in range(6)}
    if sf7_250:
        rates[6] = DataRate(6, 7, 250_000, 242)
    return Region(name, rates, rx2_mhz, duty)


def _us_like(name: str) -> Region:
    # RP002 downlink data rates DR8–13 = SF12…SF7 at 500 kHz; payload 53/129/242/242/242/242.
    sizes = {8: 53, 9: 129}
    rates = {dr: DataRate(dr, 20 - dr, 500_000, sizes.get(dr, 242)) for dr in range(8, 14)}
    return Region(name, rates, 923.3, 1.0)


REGIONS: dict[str, Region] = {
    # EU868 RX2 is 869.525 MHz, in sub-band g3 (869.4–869.65 MHz) where ETSI allows 10 %.
    "EU868": _eu_like("EU868", 869.525, 0.10),
    "US915": _us_like("US915"),
    "AU915": _us_like("AU915"),
    "AS923": _eu_like("AS923", 923.2, 1.0),
    "IN865": _eu_like("IN865", 866.550, 1.0, sf7_250=False),
    "KR920": _eu_like("KR920", 921.9, 1.0, sf7_250=False),
}


def region(name: str) -> Region:
    try:
        return REGIONS[name]
    except KeyError:
        raise ValueError(f"unknown LoRaWAN region {name!r}; known: {', '.join(REGIONS)}") from None
