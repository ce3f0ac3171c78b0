"""The virtual robot's HTTP server (stdlib ``http.server``, one thread a request)."""

from __future__ import annotations

import json
import math
import threading
import time
from dataclasses import dataclass
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any
from urllib.parse import parse_qs, urlsplit

import numpy as np

from detection.camera import Camera, Pose, wrap_angle
from detection.render.frame import Exposure, Optics, Source, render_frame
from detection.render.physics import Waveform
from detection.render.presets import node_wave
from simulator.robot.scene import Scene, default_scene

RESOLUTIONS = ((320, 240), (640, 480), (1280, 720), (1920, 1080))
HFOV_DEG = 62.0
FRAME_RATE = 30.0
BLANKING_ROWS = 45
MAX_SPEED_M_S = 0.5
MAX_TURN_DEG_S = 90.0
MAX_DURATION_MS = 10_000
NODE_RATE_DN_PER_US = 1.0  # signal of a fully-on node at gain 1
MAX_BODY = 64 * 1024


@dataclass
class CameraSettings:
    """Defaults fit for VLP: an exposure short enough to resolve kHz stripes at
    this row time (~63 µs at 480 rows), a gain that keeps the nodes unsaturated."""

    exposure_us: float = 100.0
    gain: float = 2.0
    width: int = 640
    height: int = 480

    def to_dict(self) -> dict:
        return {"exposure_us": self.exposure_us, "gain": self.gain, "width": self.width, "height": self.height}


class BadRequest(ValueError):
    """A request the protocol does not allow; its message goes back as the error."""


class VirtualRobot:
    """The robot's state: pose, camera settings and the scene it drives under."""

    def __init__(self, scene: Scene | None = None, seed: int = 0):
        self.scene = scene or default_scene()
        self.pose = self.scene.start
        self.settings = CameraSettings()
        self._rng = np.random.default_rng(seed)
        self._lock = threading.Lock()
        self._clock0 = time.monotonic()
        self._phases = {n.name: float(self._rng.uniform()) for n in self.scene.nodes}

    # --- camera --------------------------------------------------------------------

    def camera(self) -> Camera:
        s = self.settings
        focal = (s.width / 2) / math.tan(math.radians(HFOV_DEG) / 2)
        row_time = 1e6 / (FRAME_RATE * (s.height + BLANKING_ROWS))
        return Camera(focal, (s.width - 1) / 2, (s.height - 1) / 2, row_time, self.scene.height_m, s.exposure_us)

    def frame(self, fmt: str = "jpeg") -> tuple[bytes, str, Camera]:
        """Render what the camera sees now."""
        with self._lock:
            pose, s, cam = self.pose, self.settings, self.camera()
            rng = np.random.default_rng(self._rng.integers(1 << 62))
        sources = [
            Source(
                "node",
                n.name,
                n.x,
                n.y,
                "disk",
                (self.scene.node_radius_m,) * 2,
                node_wave(n.modulation, n.frequency_hz, n.duty_cycle, self._phases[n.name]),
            )
            for n in self.scene.nodes
        ]
        sources += [
            Source(
                "fixture",
                f"fixture-{i}",
                f.x,
                f.y,
                "rect",
                (f.length_m / 2, f.width_m / 2),
                Waveform("const"),
                brightness=0.8,
                angle=f.angle,
            )
            for i, f in enumerate(self.scene.fixtures)
        ]
        level = NODE_RATE_DN_PER_US * s.exposure_us * s.gain
        optics = Optics(
            background_dn=min(200.0, 0.01 * s.exposure_us * s.gain + 4.0),
            jpeg_quality=None if fmt == "png" else 90,
        )
        exposure = Exposure(s.width, s.height, cam, level, t0_s=time.monotonic() - self._clock0)
        rendered = render_frame(sources, pose, exposure, optics, rng)
        ctype = "image/png" if fmt == "png" else "image/jpeg"
        return rendered.encoded, ctype, cam

    def update_settings(self, data: Any) -> CameraSettings:
        if not isinstance(data, dict):
            raise BadRequest("camera settings must be a JSON object")
        unknown = sorted(set(data) - {"exposure_us", "gain", "width", "height"})
        if unknown:
            raise BadRequest(f"unknown camera setting {unknown[0]!r}")
        with self._lock:
            s = CameraSettings(**self.settings.to_dict())
            if "exposure_us" in data:
                s.exposure_us = _bounded(data["exposure_us"], "exposure_us", 10.0, 100_000.0)
            if "gain" in data:
                s.gain = _bounded(data["gain"], "gain", 0.1, 16.0)
            width = int(_bounded(data.get("width", s.width), "width", 1, 10_000))
            height = int(_bounded(data.get("height", s.height), "height", 1, 10_000))
            if (width, height) not in RESOLUTIONS:
                allowed = ", ".join(f"{w}x{h}" for w, h in RESOLUTIONS)
                raise BadRequest(f"resolution {width}x{height} is not supported (choose {allowed})")
            s.width, s.height = width, height
            self.settings = s
            return s

    # --- motion --------------------------------------------------------------------

    def drive(self, data: Any) -> Pose:
        """Move at once by what the command would do in its duration."""
        if not isinstance(data, dict):
            raise BadRequest("drive command must be a JSON object")
        direction = data.get("direction")
        if direction not in ("forward", "backward", "left", "right", "rotate_left", "rotate_right", "stop"):
            raise BadRequest(f"unknown direction {direction!r}")
        speed = _bounded(data.get("speed", 0.5), "speed", 0.0, 1.0)
        duration = _bounded(data.get("duration_ms", 0), "duration_ms", 0, MAX_DURATION_MS) / 1000.0
        with self._lock:
            p = self.pose
            step = MAX_SPEED_M_S * speed * duration
            turn = math.radians(MAX_TURN_DEG_S) * speed * duration
            c, s = math.cos(p.yaw), math.sin(p.yaw)
            # The camera's +u axis is the robot's forward; +v (image down) its right.
            moves = {
                "forward": (step * c, step * s, 0.0),
                "backward": (-step * c, -step * s, 0.0),
                "left": (step * s, -step * c, 0.0),
                "right": (-step * s, step * c, 0.0),
                "rotate_left": (0.0, 0.0, -turn),
                "rotate_right": (0.0, 0.0, turn),
                "stop": (0.0, 0.0, 0.0),
            }
            dx, dy, dyaw = moves[direction]
            self.pose = Pose(p.x + dx, p.y + dy, wrap_angle(p.yaw + dyaw))
            return self.pose


def _bounded(value: Any, name: str, lo: float, hi: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise BadRequest(f"{name} must be a number")
    if not lo <= value <= hi:
        raise BadRequest(f"{name} must be between {lo:g} and {hi:g}, got {value:g}")
    return float(value)


class _Handler(BaseHTTPRequestHandler):
    server: RobotServer
    protocol_version = "HTTP/1.1"

    def log_message(self, fmt: str, *args) -> None:  # quiet unless asked
        if self.server.verbose:
            super().log_message(fmt, *args)

    def _send(self, status: int, body: bytes, ctype: str, headers: dict | None = None) -> None:
        self.send_response(status)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(body)))
        for k, v in (headers or {}).items():
            self.send_header(k, v)
        self.end_headers()
        self.wfile.write(body)

    def _json(self, status: int, data: Any) -> None:
        self._send(status, json.dumps(data).encode(), "application/json")

    def _body(self) -> Any:
        length = int(self.headers.get("Content-Length") or 0)
        if length > MAX_BODY:
            raise BadRequest("request body too large")
        raw = self.rfile.read(length) if length else b""
        try:
            return json.loads(raw or b"null")
        except (json.JSONDecodeError, UnicodeDecodeError):
            raise BadRequest("request body is not JSON") from None

    def _route(self, method: str) -> None:
        url = urlsplit(self.path)
        robot = self.server.robot
        routes = {
            "/camera/frame": ("GET",),
            "/camera/settings": ("GET", "PUT"),
            "/drive": ("POST",),
            "/pose": ("GET",),
        }
        try:
            if url.path not in routes:
                return self._json(HTTPStatus.NOT_FOUND, {"error": f"no such resource {url.path}"})
            if method not in routes[url.path]:
                return self._json(HTTPStatus.METHOD_NOT_ALLOWED, {"error": f"{method} not allowed on {url.path}"})
            if url.path == "/camera/frame":
                fmt = parse_qs(url.query).get("format", ["jpeg"])[0]
                if fmt not in ("jpeg", "png"):
                    raise BadRequest("format must be jpeg or png")
                body, ctype, cam = robot.frame(fmt)
                headers = {
                    "X-Row-Time-Us": f"{cam.row_time_us:.4f}",
                    "X-Exposure-Us": f"{cam.exposure_us:.1f}",
                    "X-Focal-Px": f"{cam.focal_px:.3f}",
                    "Cache-Control": "no-store",
                }
                return self._send(HTTPStatus.OK, body, ctype, headers)
            if url.path == "/camera/settings":
                if method == "PUT":
                    robot.update_settings(self._body())
                return self._json(HTTPStatus.OK, robot.settings.to_dict())
            if url.path == "/drive":
                robot.drive(self._body())
                return self._json(HTTPStatus.OK, {"status": "ok"})
            return self._json(HTTPStatus.OK, robot.pose.to_dict())
        except BadRequest as exc:
            return self._json(HTTPStatus.BAD_REQUEST, {"error": str(exc)})

    def do_GET(self) -> None:  # noqa: N802 - http.server's naming
        self._route("GET")

    def do_PUT(self) -> None:  # noqa: N802
        self._route("PUT")

    def do_POST(self) -> None:  # noqa: N802
        self._route("POST")


class RobotServer(ThreadingHTTPServer):
    """An HTTP server bound to one :class:`VirtualRobot`."""

    daemon_threads = True

    def __init__(self, address: tuple[str, int], robot: VirtualRobot, verbose: bool = False):
        super().__init__(address, _Handler)
        self.robot = robot
        self.verbose = verbose

    @property
    def url(self) -> str:
        host, port = self.server_address[:2]
        return f"http://{host}:{port}"


def start_robot_server(
    scene: Scene | None = None, host: str = "127.0.0.1", port: int = 0, seed: int = 0
) -> tuple[RobotServer, threading.Thread]:
    """Serve a virtual robot from a background thread; ``server.shutdown()`` stops it."""
    server = RobotServer((host, port), VirtualRobot(scene, seed))
    thread = threading.Thread(target=server.serve_forever, name="virtual-robot", daemon=True)
    thread.start()
    return server, thread
