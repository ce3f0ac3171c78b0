import io
import json

import cv2
import numpy as np
import pytest

from detection.cli import detect_images, evaluate_directory, render
from detection.inputs import InputError
from detection.tests import frames


@pytest.fixture
def frame_file(tmp_path):
    image, _, _ = frames.render(
        [frames.node_source(n) for n in frames.THREE_NODES], level=500.0, cam=frames.camera(exposure_us=2000.0)
    )
    path = tmp_path / "frame.png"
    cv2.imwrite(str(path), image)
    return path


def test_detect_prints_one_json_object_per_image(frame_file, tmp_path):
    cam = tmp_path / "cam.json"
    cam.write_text(json.dumps({"focal_px": frames.FOCAL, "height_m": frames.HEIGHT_M, "row_time_us": 30}))
    out = io.StringIO()
    failures = detect_images([str(frame_file), str(frame_file)], out, camera_path=str(cam), as_json=True)
    lines = out.getvalue().splitlines()
    assert failures == [] and len(lines) == 2
    first = json.loads(lines[0])
    assert first["image"] == str(frame_file) and len(first["detections"]) == 3


def test_detect_prints_a_readable_line_without_json(frame_file):
    out = io.StringIO()
    detect_images([str(frame_file)], out, detector="cht")
    assert out.getvalue().startswith(f"{frame_file}: 640×480, 3 node(s)")


def test_detect_reports_a_bad_image_and_goes_on(frame_file, tmp_path):
    bad = tmp_path / "bad.jpg"
    bad.write_bytes(b"\xff\xd8\xff\xe0 not really")
    out = io.StringIO()
    failures = detect_images([str(bad), str(frame_file)], out, as_json=True)
    assert len(failures) == 1 and "bad.jpg" in failures[0]
    assert len(out.getvalue().splitlines()) == 1


def test_detect_refuses_bad_inputs_before_reading_images(frame_file, tmp_path):
    nodes = tmp_path / "nodes.json"
    nodes.write_text(json.dumps([{"name": "A"}]))
    with pytest.raises(InputError, match=r"nodes\.json\[0\]: missing key 'x'"):
        detect_images([str(frame_file)], io.StringIO(), nodes_path=str(nodes))
    with pytest.raises(InputError, match="unknown detector 'hough'"):
        detect_images([str(frame_file)], io.StringIO(), detector="hough")


def test_a_dataset_is_rendered_and_evaluated_with_a_report(tmp_path):
    log = io.StringIO()
    manifest = render(str(tmp_path / "ds"), 6, seed=3, preset="thesis", stream=log)
    assert manifest.is_file() and "render thesis" in log.getvalue()
    summaries, report = evaluate_directory(str(tmp_path / "ds"), ["blob", "cht"], stream=log)
    assert set(summaries) == {"blob", "cht"}
    assert summaries["blob"]["frames"] == 6 and summaries["blob"]["ground_truth"] > 0
    page = report.read_text()
    assert "blob: Misses" in page and "cht: False alarms" in page and "<table>" in page
    best, first = (
        summaries["blob"][k]["640x480"]
        for k in ("ms_per_frame_median_by_size", "ms_per_frame_median_first_run_by_size")
    )
    assert f"<th>ms per 640x480 frame (median: fastest run / first run)</th><td>{best} / {first}</td>" in page


def test_evaluation_refuses_a_directory_without_a_dataset(tmp_path):
    with pytest.raises(InputError, match="no dataset manifest"):
        evaluate_directory(str(tmp_path))


def test_the_report_shows_a_crop_for_every_miss(tmp_path):
    from detection.evaluation import DetectorScore
    from detection.report import write_report

    s = DetectorScore("blob")
    s.failures = [{"frame": "f", "misses": [{"bbox": [10, 10, 20, 20], "name": "A"}], "false_alarms": []}]
    s.fn = 1
    page = write_report(tmp_path / "r.html", {"blob": s}, lambda _: np.zeros((60, 60, 3), np.uint8)).read_text()
    assert page.count("data:image/png;base64,") == 1 and "blob: Misses (1)" in page
