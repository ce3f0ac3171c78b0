"""LoRa time on air (Semtech's formula) and the regions' downlink data rates."""

import pytest

from configs import airtime


@pytest.mark.parametrize(
    ("phy_bytes", "sf", "crc", "expected_ms"),
    [
        (13, 7, True, 46.336),
        (13, 12, True, 1155.072),
        (23, 12, False, 1482.752),
        (64, 12, False, 2793.472),
    ],
)
def test_it_matches_the_reference_vectors_at_bw125_cr45_preamble_8(phy_bytes, sf, crc, expected_ms):
    assert airtime.time_on_air_ms(phy_bytes, sf, 125_000, crc=crc) == pytest.approx(expected_ms, abs=1e-6)


def test_low_data_rate_optimisation_is_on_for_sf11_and_sf12_at_125_khz_only():
    # Forcing DE off at SF12 must give a different (shorter) frame than LoRaWAN's default.
    assert airtime.time_on_air_ms(64, 12, crc=False) > airtime.time_on_air_ms(
        64, 12, crc=False, low_data_rate_optimize=False
    )
    assert airtime.time_on_air_ms(64, 10, crc=False) == airtime.time_on_air_ms(
        64, 10, crc=False, low_data_rate_optimize=False
    )


def test_a_downlink_adds_thirteen_bytes_of_lorawan_overhead_and_has_no_crc():
    dr0 = airtime.region("EU868").data_rate(0)
    assert dr0.downlink_airtime_ms(10) == pytest.approx(1482.752)
    assert dr0.downlink_airtime_ms(51) == pytest.approx(2793.472)


@pytest.mark.parametrize(("dr", "limit"), [(0, 51), (1, 51), (2, 51), (3, 115), (4, 242), (5, 242), (6, 242)])
def test_eu868_payload_limits_follow_the_data_rate(dr, limit):
    assert airtime.region("EU868").data_rate(dr).max_payload_bytes == limit


def test_eu868_rx2_has_a_ten_percent_duty_cycle_and_us915_none():
    assert airtime.region("EU868").rx2_frequency_mhz == 869.525
    assert airtime.region("EU868").rx2_duty_cycle == 0.10
    assert airtime.region("US915").rx2_duty_cycle == 1.0
    assert str(airtime.region("US915").data_rate(8)) == "DR8 (SF12/500 kHz)"


def test_it_refuses_unknown_regions_data_rates_and_spreading_factors():
    with pytest.raises(ValueError, match="DR7 is not a LoRa downlink data rate of EU868"):
        airtime.region("EU868").data_rate(7)
    with pytest.raises(ValueError, match="unknown LoRaWAN region"):
        airtime.region("XX123")
    with pytest.raises(ValueError, match="spreading factor"):
        airtime.time_on_air_ms(10, 13)
