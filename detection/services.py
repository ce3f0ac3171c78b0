"""Captures: a frame (uploaded or fetched from the robot) through the pipeline, kept with its result.

The API creates a pending capture and a Celery task runs it (``run_capture``);
periodic fetching re-schedules itself per robot. Every outcome is traced. This
module never imports ``detection.tasks``: it sends ``detection.signals``, whose
receivers there enqueue the tasks.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

from django.conf import settings
from django.core.cache import cache
from django.core.files.base import ContentFile
from django.db import transaction
from django.utils import timezone

from configs.choices import Modulation
from configs.services import current_lights
from detection import limits
from detection.annotate import annotate, encode_png
from detection.camera import Camera
from detection.choices import CaptureSource, CaptureState
from detection.imageio import ImageError, decode_image, sniff_image_type
from detection.lights import NodeLight
from detection.models import Capture, Robot
from detection.pipeline import process_frame
from detection.robot_client import RobotClient, RobotError, robot_url_problem
from detection.signals import capture_pending, periodic_fetch_started
from nodes.models import Testbed
from vlp_site.trace.choices import Level
from vlp_site.trace.services import emit

CAMERA_FIELDS = ("focal_px", "cx", "cy", "row_time_us", "height_m", "exposure_us", "readout_axis")


def node_lights(testbed: Testbed) -> list[NodeLight]:
    """The testbed's lit nodes of known ceiling position, with the light each currently shows.

    The frequency is what the node reported it generates when it did, else the
    requested one; a sine's bright fraction is one half.
    """
    lights = []
    for row in current_lights(testbed).values():
        node = row.node
        if row.modulation == Modulation.OFF or node.x is None or node.y is None:
            continue
        frequency = row.achieved_frequency_hz or row.frequency_hz
        duty = row.duty_cycle_pct / 100 if row.modulation == Modulation.PWM else 0.5
        lights.append(NodeLight(node.name, node.x, node.y, row.modulation, float(frequency), duty))
    return sorted(lights, key=lambda light: light.name)


def robot_client(robot: Robot, *, timeout_s: float | None = None) -> RobotClient:
    """A client for the robot, if its address is still an allowed one (the setting may have changed)."""
    problem = robot_url_problem(robot.base_url, settings.ROBOT_ALLOWED_ORIGINS)
    if problem:
        raise RobotError(f"the robot's address is not usable: {problem}")
    return RobotClient(robot.base_url) if timeout_s is None else RobotClient(robot.base_url, timeout=timeout_s)


# --- the robot: its address, its camera, its motion


def set_robot(testbed: Testbed, *, base_url: str, height_m: float | None = None, user) -> Robot:
    """Set (or first create) the testbed's robot; a ``ValidationError`` names the field at fault.

    A missing ``height_m`` keeps the robot's (or the model's default for a new one).
    """
    robot = Robot.objects.filter(testbed=testbed).first() or Robot(testbed=testbed)
    robot.base_url = base_url
    if height_m is not None:
        robot.height_m = height_m
    robot.full_clean()
    robot.save()
    emit(
        testbed,
        "robot.configured",
        f"Robot set to {robot.base_url}, ceiling {robot.height_m} m above the lens.",
        actor=_user(user),
    )
    return robot


def robot_of(testbed: Testbed) -> Robot:
    """The testbed's robot, or a ``RobotError`` saying to set its address first."""
    robot = Robot.objects.filter(testbed=testbed).first()
    if robot is None:
        raise RobotError(f"testbed {testbed.slug} has no robot; set its address first")
    return robot


def probe_robot(robot: Robot, *, timeout_s: float = limits.ROBOT_PROBE_TIMEOUT_S) -> dict:
    """Whether the robot answers: its camera settings, or a ``RobotError`` (a short timeout: a page waits)."""
    return robot_client(robot, timeout_s=timeout_s).get_settings()


def camera_settings(robot: Robot) -> dict:
    """The robot camera's settings as the robot reports them."""
    return robot_client(robot).get_settings()


def set_camera_settings(robot: Robot, settings_: dict, *, user) -> dict:
    """Send camera settings to the robot; answers the settings now in force (traced)."""
    answer = robot_client(robot).put_settings(**settings_)
    emit(robot.testbed, "robot.camera", f"Camera settings: {settings_}.", actor=_user(user))
    return answer


def drive_robot(
    robot: Robot,
    *,
    direction: str,
    speed: float = limits.DRIVE_SPEED_DEFAULT,
    duration_ms: int = limits.DRIVE_DURATION_DEFAULT_MS,
    user,
) -> dict:
    """One drive command; answers what the robot said (traced)."""
    answer = robot_client(robot).drive(direction=direction, speed=speed, duration_ms=duration_ms)
    emit(
        robot.testbed,
        "robot.drive",
        f"Drive {direction} at {speed:.0%} for {duration_ms} ms.",
        actor=_user(user),
        data={"direction": direction, "speed": speed, "duration_ms": duration_ms},
    )
    return answer


# The status indicator asks every page load whether the robot answers: a short question
# (limits.ROBOT_CHECK_TIMEOUT_S), its answer kept a while (limits.ROBOT_CHECK_TTL_S), and
# one asker at a time, so a dead robot costs one page at most and the others nothing.


@dataclass(frozen=True)
class RobotCheck:
    """Whether the robot answered ``GET /camera/settings``; ``state``: answers, no answer or checking."""

    state: str
    detail: str = ""
    checked_at: float | None = None  # epoch seconds


def check_robot(robot: Robot) -> RobotCheck:
    """Does the robot answer? Cached for ``limits.ROBOT_CHECK_TTL_S``; never waits longer than
    ``limits.ROBOT_CHECK_TIMEOUT_S``, and not at all while another request is asking."""
    key = f"robot-check:{robot.pk}:{robot.base_url}"
    found = cache.get(key)
    if found is not None:
        return RobotCheck(**found)
    if not cache.add(key + ":asking", 1, timeout=limits.ROBOT_CHECK_TIMEOUT_S + 1):
        return RobotCheck("checking", "another request is asking the robot")
    try:
        probe_robot(robot, timeout_s=limits.ROBOT_CHECK_TIMEOUT_S)
    except RobotError as exc:
        result = RobotCheck("no answer", str(exc), time.time())
    else:
        result = RobotCheck("answers", "", time.time())
    cache.set(
        key,
        {"state": result.state, "detail": result.detail, "checked_at": result.checked_at},
        limits.ROBOT_CHECK_TTL_S,
    )
    cache.delete(key + ":asking")
    return result


def create_upload_capture(*, testbed: Testbed, user, data: bytes, filename: str, camera: dict, detector: str = ""):
    """Keep an uploaded frame as a pending capture; refuse what is not a decodable PNG or JPEG.

    The client's filename and media type are never trusted: the file is stored under a
    name of ours with the extension of the format its bytes are, and served as that.
    """
    shown = _shown_name(filename)
    decode_image(data, shown, gray=True)  # raises ImageError with a message naming the file
    kind = sniff_image_type(data)
    if kind is None:
        raise ImageError(f"{shown}: only PNG and JPEG frames are kept")
    capture = Capture(
        testbed=testbed,
        source=CaptureSource.UPLOAD,
        created_by=_user(user),
        detector=detector,
        camera={k: v for k, v in camera.items() if k in CAMERA_FIELDS and v is not None},
    )
    capture.frame.save(f"upload.{kind[1]}", ContentFile(data), save=False)
    try:
        capture.save()
    except BaseException:
        capture.frame.delete(save=False)  # a failed upload leaves no file behind
        raise
    _enqueue(capture)
    return capture


def _shown_name(filename: str | None) -> str:
    """The client's filename as it may appear in a message: printable, short."""
    name = "".join(ch for ch in (filename or "") if ch.isprintable())[:80]
    return name or "frame"


def create_robot_capture(*, testbed: Testbed, user, detector: str = "") -> Capture:
    """A pending capture whose frame the worker fetches from the testbed's robot."""
    robot_of(testbed)
    capture = Capture.objects.create(
        testbed=testbed, source=CaptureSource.ROBOT, created_by=_user(user), detector=detector
    )
    _enqueue(capture)
    return capture


def _enqueue(capture: Capture) -> None:
    # detection.tasks receives the signal and enqueues run_capture (this module never imports the tasks).
    transaction.on_commit(lambda: capture_pending.send(sender=Capture, capture_id=capture.pk))


def run_capture(capture_id: int) -> Capture | None:
    """Fetch (for a robot capture), detect, identify, localise, annotate; idempotent."""
    capture = Capture.objects.select_related("testbed").filter(pk=capture_id).first()
    if capture is None or capture.state != CaptureState.PENDING:
        return capture
    try:
        image = _frame_of(capture)
        camera = Camera(**{key: capture.camera.get(key) for key in CAMERA_FIELDS})
        frame = process_frame(image, camera, node_lights(capture.testbed), capture.detector or None)
    except (RobotError, ImageError, ValueError, KeyError) as exc:
        return _fail(capture, str(exc))
    result = frame.to_dict(image=capture.frame.name)
    capture.annotated.save(
        f"capture-{capture.pk}-annotated.png", ContentFile(encode_png(annotate(image, result))), save=False
    )
    updated = Capture.objects.filter(pk=capture.pk, state=CaptureState.PENDING).update(
        state=CaptureState.DONE,
        result=result,
        elapsed_ms=frame.elapsed_ms,
        detector=frame.detector,
        annotated=capture.annotated.name,
        frame=capture.frame.name,
        camera=capture.camera,
        finished_at=timezone.now(),
    )
    if updated:
        emit(
            capture.testbed,
            "capture.done",
            _summary(capture, result),
            data={"capture": capture.pk, **_brief(result)},
            actor=capture.created_by,
        )
    capture.refresh_from_db()
    return capture


def _frame_of(capture: Capture):
    if capture.source == CaptureSource.ROBOT and not capture.frame:
        robot = Robot.objects.get(testbed=capture.testbed)
        fetched = robot_client(robot).fetch_frame()
        image = fetched.image()
        capture.camera = {**fetched.camera(robot.height_m).to_dict(), "height_m": robot.height_m}
        kind = sniff_image_type(fetched.data)
        if kind is None:
            raise RobotError("the robot's frame is neither a PNG nor a JPEG")
        capture.frame.save(f"capture-{capture.pk}.{kind[1]}", ContentFile(fetched.data), save=False)
        Robot.objects.filter(pk=robot.pk).update(last_fetch_at=timezone.now(), last_error="")
        return image
    with capture.frame.open("rb") as handle:
        return decode_image(handle.read(), capture.frame.name, gray=True)


def _fail(capture: Capture, reason: str) -> Capture:
    updated = Capture.objects.filter(pk=capture.pk, state=CaptureState.PENDING).update(
        state=CaptureState.FAILED,
        reason=reason,
        finished_at=timezone.now(),
        frame=capture.frame.name or "",
        camera=capture.camera,
    )
    if capture.source == CaptureSource.ROBOT:
        Robot.objects.filter(testbed=capture.testbed).update(last_error=reason)
    if updated:
        emit(
            capture.testbed,
            "capture.failed",
            f"Capture #{capture.pk} failed: {reason}",
            level=Level.WARNING,
            data={"capture": capture.pk},
            actor=capture.created_by,
        )
    capture.refresh_from_db()
    return capture


def _brief(result: dict) -> dict:
    return {
        "detections": len(result["detections"]),
        "nodes": [d["node"] for d in result["detections"] if d.get("node")],
        "pose": result.get("pose"),
    }


def _summary(capture: Capture, result: dict) -> str:
    brief = _brief(result)
    names = ", ".join(brief["nodes"]) or "none identified"
    pose = brief["pose"]
    where = f"; robot at x={pose['x']:.3f} m, y={pose['y']:.3f} m, yaw={math.degrees(pose['yaw']):.1f}°" if pose else ""
    return f"Capture #{capture.pk}: {brief['detections']} node(s) found ({names}){where}."


# --- periodic fetching


@transaction.atomic
def start_periodic(robot: Robot, period_s: float, *, user) -> Robot:
    """Fetch and detect every ``period_s`` seconds until stopped (one chain per robot)."""
    robot = Robot.objects.select_for_update().get(pk=robot.pk)
    robot.fetch_period_s = period_s
    robot.fetch_generation += 1
    robot.full_clean()
    robot.save(update_fields=["fetch_period_s", "fetch_generation"])
    generation = robot.fetch_generation
    transaction.on_commit(lambda: periodic_fetch_started.send(sender=Robot, robot_id=robot.pk, generation=generation))
    emit(
        robot.testbed,
        "robot.periodic_started",
        f"Fetching a frame every {period_s:g} s.",
        actor=user,
        data={"period_s": period_s},
    )
    return robot


@transaction.atomic
def stop_periodic(robot: Robot, *, user) -> Robot:
    robot = Robot.objects.select_for_update().get(pk=robot.pk)
    robot.fetch_period_s = None
    robot.fetch_generation += 1
    robot.save(update_fields=["fetch_period_s", "fetch_generation"])
    emit(robot.testbed, "robot.periodic_stopped", "Periodic fetching stopped.", actor=user)
    return robot


def periodic_tick(robot_id: int, generation: int) -> float | None:
    """One periodic fetch; returns the delay before the next, or None when this chain is over."""
    robot = Robot.objects.select_related("testbed").filter(pk=robot_id).first()
    if robot is None or robot.fetch_generation != generation or robot.fetch_period_s is None:
        return None
    capture = Capture.objects.create(testbed=robot.testbed, source=CaptureSource.ROBOT)
    run_capture(capture.pk)
    return robot.fetch_period_s


def _user(user):
    return user if getattr(user, "is_authenticated", False) else None


def recent_poses(testbed: Testbed, count: int) -> list[dict]:
    """The robot's poses of the testbed's latest ``count`` finished captures that found one, oldest
    first: ``{"capture", "at", "x", "y", "yaw"}`` (one query; only the pose of each result is read)."""
    rows = (
        Capture.objects.filter(testbed=testbed, state=CaptureState.DONE)
        .exclude(result__pose=None)
        .order_by("-created_at", "-pk")
        .values_list("pk", "created_at", "result__pose")[:count]
    )
    poses = []
    for pk, at, pose in reversed(rows):
        if isinstance(pose, dict) and all(isinstance(pose.get(key), int | float) for key in ("x", "y", "yaw")):
            poses.append({"capture": pk, "at": at.isoformat(), "x": pose["x"], "y": pose["y"], "yaw": pose["yaw"]})
    return poses
