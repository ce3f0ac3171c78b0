"""A client for the robot HTTP protocol (docs/robot-protocol.md).

``GET /camera/frame`` → PNG or JPEG with ``X-Row-Time-Us``, ``X-Exposure-Us``,
``X-Focal-Px``; ``GET``/``PUT /camera/settings`` ``{exposure_us, gain, width,
height}``; ``POST /drive`` ``{direction, speed, duration_ms}``; and, on the virtual
robot only, ``GET /pose`` → ``{x, y, yaw}``.

Every call has a timeout, and every failure — refused connection, timeout, an HTTP
error, a body or header that is not what the protocol says — raises one
:class:`RobotError` whose message says what went wrong and where.
"""

from __future__ import annotations

import json
import math
import urllib.error
import urllib.parse
import urllib.request
from dataclasses import dataclass
from typing import Any

import numpy as np

from detection.camera import READOUT_AXES, Camera, Pose
from detection.imageio import ImageError, decode_image

DIRECTIONS = ("forward", "backward", "left", "right", "rotate_left", "rotate_right", "stop")
SETTINGS_KEYS = ("exposure_us", "gain", "width", "height")
MAX_FRAME_BYTES = 64 * 1024 * 1024


class RobotError(RuntimeError):
    """The robot could not be reached or did not answer by the protocol."""


def origin_of(url: str) -> str:
    """``scheme://host:port`` of an http(s) URL, the port always written out."""
    parts = urllib.parse.urlsplit(url)
    port = parts.port or (443 if parts.scheme == "https" else 80)
    host = f"[{parts.hostname}]" if parts.hostname and ":" in parts.hostname else parts.hostname
    return f"{parts.scheme}://{host}:{port}"


def robot_url_problem(url: str, allowed_origins: list[str]) -> str | None:
    """Why ``url`` may not be a robot's address, or None.

    A robot is reached by the server, so its address decides which host and port the
    server connects to: only an http(s) origin the deployment allows
    (``ROBOT_ALLOWED_ORIGINS``), with no credentials, query or fragment.
    """
    try:
        parts = urllib.parse.urlsplit(url)
        parts.port  # noqa: B018 - raises ValueError for a port that is no number or out of range
    except ValueError:
        return "it is not a valid URL"
    if parts.scheme not in ("http", "https") or not parts.hostname:
        return "it must be an http:// or https:// URL with a host"
    if parts.username is not None or parts.password is not None:
        return "it must not hold a user name or password"
    if parts.query or parts.fragment or url.endswith(("?", "#")):
        return "it must not have a query or fragment"
    allowed = {origin_of(origin) for origin in allowed_origins}
    if origin_of(url) not in allowed:
        shown = ", ".join(sorted(allowed)) or "none"
        return f"{origin_of(url)} is not an allowed robot address (ROBOT_ALLOWED_ORIGINS: {shown})"
    return None


class _NoRedirects(urllib.request.HTTPRedirectHandler):
    # A redirect would take the server to a host and port nobody allowed.
    def redirect_request(self, req, fp, code, msg, headers, newurl):
        raise urllib.error.HTTPError(req.full_url, code, "redirects are not followed", headers, fp)


_OPENER = urllib.request.build_opener(_NoRedirects)


@dataclass(frozen=True)
class RobotFrame:
    """A frame as the robot sent it, with the camera figures from its headers."""

    data: bytes
    content_type: str
    row_time_us: float
    exposure_us: float
    focal_px: float
    readout_axis: str = "y"  # X-Readout-Axis: the image axis the sensor's rows advance along

    def image(self) -> np.ndarray:
        """The frame's gray levels, for the pipeline (validated: see
        :func:`detection.imageio.decode_image`)."""
        try:
            return decode_image(self.data, "robot frame", gray=True)
        except ImageError as exc:
            raise RobotError(str(exc)) from None

    def camera(self, height_m: float | None = None) -> Camera:
        """The camera of this frame; the ceiling height is the testbed's, not the robot's."""
        return Camera(
            focal_px=self.focal_px,
            row_time_us=self.row_time_us,
            exposure_us=self.exposure_us,
            height_m=height_m,
            readout_axis=self.readout_axis,
        )


class RobotClient:
    """Talks to one robot at ``base_url`` (e.g. ``http://127.0.0.1:8081``)."""

    def __init__(self, base_url: str, timeout: float = 5.0):
        if not base_url.startswith(("http://", "https://")):
            raise RobotError(f"robot address must start with http:// or https://, got {base_url!r}")
        if timeout <= 0:
            raise RobotError("timeout must be positive")
        self.base_url = base_url.rstrip("/")
        self.timeout = timeout

    # --- the protocol ------------------------------------------------------------------

    def fetch_frame(self) -> RobotFrame:
        """``GET /camera/frame``."""
        body, headers = self._request("GET", "/camera/frame", limit=MAX_FRAME_BYTES)
        ctype = headers.get("Content-Type", "").split(";")[0].strip().lower()
        if ctype not in ("image/png", "image/jpeg"):
            raise RobotError(f"GET /camera/frame: expected a PNG or JPEG, got Content-Type {ctype or 'none'!r}")
        return RobotFrame(
            data=body,
            content_type=ctype,
            row_time_us=self._header_number(headers, "X-Row-Time-Us"),
            exposure_us=self._header_number(headers, "X-Exposure-Us"),
            focal_px=self._header_number(headers, "X-Focal-Px"),
            readout_axis=self._readout_axis(headers),
        )

    @staticmethod
    def _readout_axis(headers) -> str:
        """``X-Readout-Axis`` (optional, ``y`` when absent): ``y`` or ``x``."""
        value = (headers.get("X-Readout-Axis") or "y").strip().lower()
        if value not in READOUT_AXES:
            raise RobotError(f"GET /camera/frame: X-Readout-Axis must be y or x, got {value!r}")
        return value

    def get_settings(self) -> dict:
        """``GET /camera/settings``."""
        return self._settings(self._json("GET", "/camera/settings"), "GET /camera/settings")

    def put_settings(self, **settings: Any) -> dict:
        """``PUT /camera/settings`` with any of exposure_us, gain, width, height."""
        unknown = sorted(set(settings) - set(SETTINGS_KEYS))
        if unknown:
            raise RobotError(f"unknown camera setting {unknown[0]!r} (allowed: {', '.join(SETTINGS_KEYS)})")
        for key, value in settings.items():
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
                raise RobotError(f"camera setting {key!r} must be a positive number, got {value!r}")
        return self._settings(self._json("PUT", "/camera/settings", settings), "PUT /camera/settings")

    def drive(self, direction: str, speed: float = 0.5, duration_ms: int = 500) -> dict:
        """``POST /drive``."""
        if direction not in DIRECTIONS:
            raise RobotError(f"direction must be one of {', '.join(DIRECTIONS)}, got {direction!r}")
        if isinstance(speed, bool) or not isinstance(speed, (int, float)) or not 0.0 <= speed <= 1.0:
            raise RobotError(f"speed must be a number 0–1, got {speed!r}")
        if isinstance(duration_ms, bool) or not isinstance(duration_ms, int) or duration_ms < 0:
            raise RobotError(f"duration_ms must be a non-negative integer, got {duration_ms!r}")
        payload = {"direction": direction, "speed": speed, "duration_ms": duration_ms}
        answer = self._json("POST", "/drive", payload)
        if not isinstance(answer, dict):
            raise RobotError("POST /drive: expected a JSON object")
        return answer

    def get_pose(self) -> Pose:
        """``GET /pose`` — the virtual robot's true pose, for evaluation."""
        data = self._json("GET", "/pose")
        try:
            return Pose(float(data["x"]), float(data["y"]), float(data["yaw"]))
        except (KeyError, TypeError, ValueError):
            raise RobotError("GET /pose: expected {x, y, yaw}") from None

    # --- plumbing ----------------------------------------------------------------------

    def _request(self, method: str, path: str, payload: Any = None, limit: int = 1 << 20) -> tuple[bytes, Any]:
        url = self.base_url + path
        data = None if payload is None else json.dumps(payload).encode()
        req = urllib.request.Request(url, data=data, method=method)
        if data is not None:
            req.add_header("Content-Type", "application/json")
        try:
            with _OPENER.open(req, timeout=self.timeout) as resp:
                body = resp.read(limit + 1)
                if len(body) > limit:
                    raise RobotError(f"{method} {path}: answer larger than {limit} bytes")
                return body, resp.headers
        except urllib.error.HTTPError as exc:
            raise RobotError(f"{method} {path}: HTTP {exc.code} {self._error_text(exc)}") from None
        except (urllib.error.URLError, OSError):
            # One message whether the port is closed, filtered or slow: an error must not
            # tell what listens where.
            raise RobotError(f"{method} {url}: no answer from the robot within {self.timeout} s") from None

    def _json(self, method: str, path: str, payload: Any = None) -> Any:
        body, _ = self._request(method, path, payload)
        try:
            return json.loads(body)
        except (json.JSONDecodeError, UnicodeDecodeError):
            raise RobotError(f"{method} {path}: the answer is not JSON") from None

    @staticmethod
    def _error_text(exc: urllib.error.HTTPError) -> str:
        try:
            body = exc.read(4096)
            message = json.loads(body).get("error")
            return str(message) if message else exc.reason
        except Exception:  # noqa: BLE001 - any unreadable error body falls back to the reason
            return str(exc.reason)

    @staticmethod
    def _header_number(headers, name: str) -> float:
        raw = headers.get(name)
        if raw is None:
            raise RobotError(f"GET /camera/frame: missing header {name}")
        try:
            value = float(raw)
        except ValueError:
            raise RobotError(f"GET /camera/frame: header {name} is not a number ({raw!r})") from None
        if not math.isfinite(value) or value <= 0:
            raise RobotError(f"GET /camera/frame: header {name} must be positive ({raw!r})")
        return value

    @staticmethod
    def _settings(data: Any, where: str) -> dict:
        if not isinstance(data, dict) or any(k not in data for k in SETTINGS_KEYS):
            raise RobotError(f"{where}: expected {{{', '.join(SETTINGS_KEYS)}}}")
        return {k: data[k] for k in SETTINGS_KEYS}
