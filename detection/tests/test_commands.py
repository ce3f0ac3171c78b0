"""The management commands, through Django's call_command (no database needed)."""

import io
import json

import cv2
import pytest
from django.core.management import CommandError, call_command

from detection.evaluation import DetectorScore
from detection.management.commands.evaluate_detection import Command as EvaluateCommand
from detection.tests import frames


@pytest.fixture
def frame_file(tmp_path):
    image, _, _ = frames.render([frames.node_source(frames.THREE_NODES[0])], level=500.0)
    path = tmp_path / "frame.png"
    cv2.imwrite(str(path), image)
    return path


def test_detect_json_is_one_line_per_image(frame_file):
    out = io.StringIO()
    call_command("detect", "--json", str(frame_file), stdout=out)
    (line,) = out.getvalue().splitlines()
    assert json.loads(line)["detections"][0]["node"] is None


def test_detect_turns_bad_input_into_a_command_error(frame_file, tmp_path):
    cam = tmp_path / "cam.json"
    cam.write_text("{not json")
    with pytest.raises(CommandError, match=r"cam\.json: not valid JSON"):
        call_command("detect", "--camera", str(cam), str(frame_file), stdout=io.StringIO())
    with pytest.raises(CommandError, match="no such file"):
        call_command("detect", str(tmp_path / "missing.png"), stdout=io.StringIO())


def test_render_then_evaluate(tmp_path):
    out = io.StringIO()
    call_command(
        "render_dataset",
        str(tmp_path),
        "--frames",
        "3",
        "--seed",
        "9",
        "--preset",
        "hard",
        stdout=out,
        stderr=io.StringIO(),
    )
    assert "wrote 3 frames" in out.getvalue()
    out = io.StringIO()
    call_command("evaluate_detection", str(tmp_path), "--detector", "blob", "--json", stdout=out, stderr=io.StringIO())
    text = out.getvalue()
    assert '"blob"' in text and "report:" in text
    assert (tmp_path / "report.html").is_file()
    # The table shows each frame size's median, best of the runs and first run alone.
    out = io.StringIO()
    call_command("evaluate_detection", str(tmp_path), "--repeats", "2", stdout=out, stderr=io.StringIO())
    summaries = json.loads(text[: text.rindex("report:")])
    sizes = summaries["blob"]["ms_per_frame_median_by_size"]
    for size in sizes:
        (row,) = [line for line in out.getvalue().splitlines() if line.startswith(f"  {size} best / first run")]
        assert row.count(" / ") == 3  # blob's and cht's pair
    with pytest.raises(CommandError, match="--repeats must be at least 1"):
        call_command("evaluate_detection", str(tmp_path), "--repeats", "0", stdout=io.StringIO())


def test_evaluate_detection_s_table_shows_the_resolvable_shares_with_their_intervals():
    score = DetectorScore("blob")
    score.resolvable, score.res_correct, score.res_freq_ok = 40, 39, 38
    rows = {line.split("  ")[0]: line for line in EvaluateCommand._table({"blob": score.summary()}).splitlines()}
    assert rows["resolvable named"].endswith("0.975 of 40 [0.87-1.00]")
    assert rows["resolvable freq within 1 %"].endswith("0.950 of 40 [0.83-0.99]")
    empty = EvaluateCommand._table({"blob": DetectorScore("blob").summary()}).splitlines()
    assert [line for line in empty if line.startswith("resolvable named")][0].endswith(" -")
