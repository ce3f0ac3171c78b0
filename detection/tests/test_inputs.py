import json

import pytest

from detection.inputs import InputError, load_camera, load_nodes, parse_camera, parse_nodes

NODE = {"name": "A", "x": 0.1, "y": 0.2, "modulation": "pwm", "frequency_hz": 1000, "duty_cycle": 0.5}


def test_a_camera_needs_only_focal_length_and_height():
    cam = parse_camera({"focal_px": 500, "height_m": 2})
    assert cam.focal_px == 500.0 and cam.cx is None and cam.row_time_us is None


def test_a_full_camera_is_read():
    cam = parse_camera({"focal_px": 500, "cx": 300, "cy": 200, "row_time_us": 25.5, "height_m": 2})
    assert (cam.cx, cam.cy, cam.row_time_us) == (300.0, 200.0, 25.5)


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"height_m": 2}, "missing key 'focal_px'"),
        ({"focal_px": "500", "height_m": 2}, "'focal_px' must be a number, got str"),
        ({"focal_px": True, "height_m": 2}, "'focal_px' must be a number, got bool"),
        ({"focal_px": -1, "height_m": 2}, "'focal_px' must be positive"),
        ({"focal_px": 500, "height_m": 2, "row_time": 20}, "unknown key 'row_time'"),
        ([1, 2], "must be a JSON object"),
    ],
)
def test_a_bad_camera_is_refused_with_the_field_named(data, message):
    with pytest.raises(InputError, match=message):
        parse_camera(data, "cam.json")


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"name": ""}, "'name' must be a non-empty string"),
        ({"modulation": "ook"}, "'modulation' must be one of pwm, sin"),
        ({"duty_cycle": 50}, "'duty_cycle' must be a fraction 0–1"),
        ({"frequency_hz": 0}, "'frequency_hz' must be positive"),
        ({"x": None}, "'x' must be a number, got NoneType"),
    ],
)
def test_a_bad_node_is_refused_with_the_field_named(change, message):
    with pytest.raises(InputError, match=r"nodes\[0\]: " + message):
        parse_nodes([{**NODE, **change}])


def test_a_node_missing_a_key_is_refused():
    data = dict(NODE)
    del data["duty_cycle"]
    with pytest.raises(InputError, match=r"nodes\[0\]: missing key 'duty_cycle'"):
        parse_nodes([data])


def test_node_names_are_unique():
    with pytest.raises(InputError, match="duplicate node name 'A'"):
        parse_nodes([NODE, NODE])


def test_files_that_are_not_json_are_named(tmp_path):
    p = tmp_path / "nodes.json"
    p.write_text("[{'name': 'A'}]")
    with pytest.raises(InputError, match=r"nodes\.json: not valid JSON \(line 1"):
        load_nodes(p)
    with pytest.raises(InputError, match="no such file"):
        load_camera(tmp_path / "missing.json")


def test_files_are_read(tmp_path):
    (tmp_path / "n.json").write_text(json.dumps([NODE]))
    (tmp_path / "c.json").write_text(json.dumps({"focal_px": 500, "height_m": 2}))
    assert load_nodes(tmp_path / "n.json")[0].name == "A"
    assert load_camera(tmp_path / "c.json").height_m == 2.0


def test_the_readout_axis_is_read_and_defaults_to_the_rows():
    assert parse_camera({"focal_px": 500, "height_m": 2}).readout_axis == "y"
    assert parse_camera({"focal_px": 500, "height_m": 2, "readout_axis": "x"}).readout_axis == "x"


@pytest.mark.parametrize("axis", ["z", "X", 1, None])
def test_a_bad_readout_axis_is_refused_with_the_field_named(axis):
    with pytest.raises(InputError, match="'readout_axis' must be one of 'y', 'x'"):
        parse_camera({"focal_px": 500, "height_m": 2, "readout_axis": axis}, "cam.json")
