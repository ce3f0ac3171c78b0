"""The virtual robot's HTTP server, spoken to with plain urllib."""

import json
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest

from simulator.robot import load_scene, start_robot_server
from simulator.robot.scene import parse_scene


@pytest.fixture
def url():
    server, thread = start_robot_server(seed=2)
    yield server.url
    server.shutdown()
    server.server_close()
    thread.join(timeout=5)


def call(url, method="GET", body=None):
    data = None if body is None else (body if isinstance(body, bytes) else json.dumps(body).encode())
    req = urllib.request.Request(url, data=data, method=method)
    try:
        with urllib.request.urlopen(req, timeout=5) as resp:
            return resp.status, resp.headers, resp.read()
    except urllib.error.HTTPError as exc:
        return exc.code, exc.headers, exc.read()


def test_a_frame_comes_with_the_camera_headers(url):
    status, headers, body = call(url + "/camera/frame?format=png")
    assert status == 200 and headers["Content-Type"] == "image/png" and body.startswith(b"\x89PNG")
    assert float(headers["X-Row-Time-Us"]) > 0 and float(headers["X-Exposure-Us"]) == 100.0
    assert float(headers["X-Focal-Px"]) > 0


def test_unknown_paths_methods_and_bodies_get_clear_errors(url):
    assert call(url + "/nope")[0] == 404
    assert call(url + "/drive")[0] == 405
    status, _, body = call(url + "/drive", "POST", b"{oops")
    assert status == 400 and json.loads(body)["error"] == "request body is not JSON"
    status, _, body = call(url + "/drive", "POST", {"direction": "forward", "speed": 3})
    assert status == 400 and "speed must be between 0 and 1" in json.loads(body)["error"]
    status, _, body = call(url + "/camera/settings", "PUT", {"gain": 0})
    assert status == 400 and "gain" in json.loads(body)["error"]


def test_drive_moves_the_pose_by_speed_and_duration(url):
    before = json.loads(call(url + "/pose")[2])
    assert call(url + "/drive", "POST", {"direction": "right", "speed": 0.5, "duration_ms": 1000})[0] == 200
    after = json.loads(call(url + "/pose")[2])
    assert abs(((after["x"] - before["x"]) ** 2 + (after["y"] - before["y"]) ** 2) ** 0.5 - 0.25) < 1e-9
    assert call(url + "/drive", "POST", {"direction": "stop", "speed": 0, "duration_ms": 0})[0] == 200
    assert json.loads(call(url + "/pose")[2]) == after


def test_a_scene_file_sets_nodes_height_and_start(tmp_path):
    path = tmp_path / "scene.json"
    path.write_text(
        json.dumps(
            {
                "height_m": 2.5,
                "start": {"x": 1.0, "y": 2.0, "yaw": 0.5},
                "nodes": [{"name": "Z", "x": 1, "y": 2, "modulation": "sin", "frequency_hz": 800, "duty_cycle": 0.5}],
                "fixtures": [{"x": 1.5, "y": 2.0, "width_m": 0.1, "length_m": 0.6}],
            }
        )
    )
    scene = load_scene(path)
    assert scene.height_m == 2.5 and [n.name for n in scene.nodes] == ["Z"] and scene.start.yaw == 0.5
    assert len(scene.fixtures) == 1
    with pytest.raises(ValueError, match=r"scene\.nodes\[0\]: missing key 'x'"):
        parse_scene({"nodes": [{"name": "Z"}]})


def test_it_runs_as_a_module_on_the_port_it_is_given():
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    root = Path(__file__).resolve().parents[3]
    proc = subprocess.Popen(
        [sys.executable, "-m", "simulator.robot", "--port", str(port)],
        cwd=root,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 20
        while True:
            try:
                status, _, body = call(f"http://127.0.0.1:{port}/pose")
                break
            except (urllib.error.URLError, ConnectionError):
                if time.monotonic() > deadline or proc.poll() is not None:
                    raise
                time.sleep(0.1)
        assert status == 200 and set(json.loads(body)) == {"x", "y", "yaw"}
    finally:
        proc.terminate()
        proc.wait(timeout=10)
