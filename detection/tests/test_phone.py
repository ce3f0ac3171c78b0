"""A full-resolution 33 MP phone photograph of striped ceiling LEDs (20 µs rows,
2–4 kHz): every LED found, read and named, in well under a second."""

import numpy as np
import pytest

from detection.evaluation import DetectorScore, frame_inputs
from detection.imageio import decode_image
from detection.pipeline import process_frame
from detection.render.dataset import frame_record, frame_specs, render_spec


@pytest.fixture(scope="module")
def photo():
    ((spec, rng),) = list(frame_specs("phone", 4242, 1))
    rendered = render_spec(spec, rng)
    image = decode_image(rendered.encoded, "phone.jpg")
    return image, frame_record(spec, rendered, "phone.jpg")


def test_the_phone_preset_renders_a_33_mp_frame_with_20_us_rows_and_2_to_4_khz_leds(photo):
    image, record = photo
    assert image.shape == (4672, 7008, 3)
    assert record["camera"]["row_time_us"] == 20.0
    assert all(2000.0 <= n["frequency_hz"] <= 4000.0 for n in record["nodes"])


def test_every_led_of_a_33_mp_photo_is_found_named_and_read_within_1_percent(photo):
    image, record = photo
    camera, nodes = frame_inputs(record)
    result = process_frame(image, camera, nodes)
    score = DetectorScore("blob")
    score.add(result, record, "phone")
    out = score.summary()
    assert out["fn"] == 0 and out["fp"] == 0
    resolved = out["identification"]["resolvable"]
    assert resolved["nodes"] == len(record["objects"]) >= 3
    assert resolved["correct"] == resolved["nodes"]
    assert resolved["frequency_within_1pct"] == 1.0
    assert out["localisation"]["position_error_m_median"] < 0.01
    # Generous for a shared test machine; the bench holds the 100 ms target.
    assert np.isfinite(result.elapsed_ms) and result.elapsed_ms < 1000.0
