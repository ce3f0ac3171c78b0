"""Real phone photographs (Luxapose's Lumia 1020 samples of its five-LED rig, 33 MP,
21.035 µs rows): every LED found, nothing else, named by the known lights, frequencies
read within 2 % at least as often as Luxapose's own pipeline (14 of 17).

The frames are fetched at test time into ``$VLP_REAL_FRAMES``
(``detection/tools/fetch_real_frames.py``); without them these tests skip.
"""

import pytest

from detection.imageio import load_image
from detection.pipeline import process_frame
from detection.tests.real_frames import camera_of, frames_dir, rig_nodes, score, truth

FOLDER, WHY = frames_dir()
pytestmark = pytest.mark.skipif(FOLDER is None, reason=WHY)
FRAMES = truth()["frames"]
LUXAPOSE_WITHIN_2PCT = 14  # of 17: the figure for Luxapose's own pipeline


@pytest.fixture(scope="module")
def results():
    out = {}
    for frame in FRAMES:
        image = load_image(FOLDER / frame["name"], gray=True)
        out[frame["name"]] = (image.shape, process_frame(image, camera_of(frame), rig_nodes()))
    return out


@pytest.mark.parametrize("frame", FRAMES, ids=[f["name"] for f in FRAMES])
def test_every_led_is_found_and_nothing_else(results, frame):
    shape, result = results[frame["name"]]
    assert (shape[1], shape[0]) == tuple(frame["size"])
    s = score(frame, result.detections)
    assert s.found == s.leds, s.errors_pct
    assert s.false == 0


@pytest.mark.parametrize("frame", FRAMES, ids=[f["name"] for f in FRAMES])
def test_every_led_is_named_by_the_known_lights(results, frame):
    s = score(frame, results[frame["name"]][1].detections)
    assert s.named == s.leds and s.named_wrong == 0


def test_frequencies_are_read_within_2_percent_as_often_as_luxapose_reads_them(results):
    scores = [score(f, results[f["name"]][1].detections) for f in FRAMES]
    assert sum(s.leds for s in scores) == 17
    assert sum(s.within for s in scores) >= LUXAPOSE_WITHIN_2PCT, [s.errors_pct for s in scores]


def test_the_wrong_readout_axis_finds_no_stripes_to_read(results):
    # A portrait photograph read as if its sensor rows were image rows: the profile
    # then runs along the stripes, and no LED is found (a steady light has none).
    frame = next(f for f in FRAMES if f["readout_axis"] == "x")
    image = load_image(FOLDER / frame["name"], gray=True)
    wrong = camera_of({**frame, "readout_axis": "y"})
    result = process_frame(image, wrong, rig_nodes())
    assert score(frame, result.detections).found == 0


def test_the_phone_under_the_rig_is_placed_within_5_cm_by_all_five_leds(results):
    # 5 cm: the phone lay on the floor 2.46 m under the rig, where a tilt of 1° moves
    # the spot seen overhead by 4 cm (Luxapose corrects each phone by 1.5-3 cm).
    frame = next(f for f in FRAMES if "phone_position_m" in f)
    pose = results[frame["name"]][1].pose
    assert pose is not None and len(pose.inliers) == 5 and not pose.outliers
    x, y = frame["phone_position_m"]
    assert ((pose.pose.x - x) ** 2 + (pose.pose.y - y) ** 2) ** 0.5 < 0.05
