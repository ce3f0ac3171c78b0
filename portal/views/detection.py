"""The Detection page: the thesis's node detection window.

The robot's connection (address, whether it answers), fetching a frame once or
periodically, the camera's settings, driving, uploading a frame; the latest
annotated frame with the nodes found in it and the robot's pose; a gallery of
past captures. Every action is a plain form posted to the page (it works before
any script runs) and calls the same ``detection.services`` function as the REST
API. With htmx, a form's answer is its own panel; fragments of the page are
served by :func:`detection_fragment` for the live updates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from django.contrib import messages
from django.core.exceptions import PermissionDenied, ValidationError
from django.core.paginator import Paginator
from django.http import Http404, HttpResponse, HttpResponseBadRequest
from django.shortcuts import redirect, render
from django.urls import reverse
from django_htmx.http import trigger_client_event

from detection import services
from detection.imageio import ImageError
from detection.models import Capture, Robot
from detection.robot_client import RobotError
from nodes.choices import Role
from portal.access import Place, testbed_page
from portal.forms.detection import (
    DIRECTION_LABELS,
    CameraForm,
    DriveForm,
    FetchForm,
    PeriodicForm,
    RobotForm,
    UploadForm,
)

GALLERY_PAGE_SIZE = 12  # captures per gallery page
LIVE_POLL_S = 2  # seconds between checks for news while the live link is down and something is under way
ROBOT_RECHECK_S = 30  # seconds between asking the robot again whether it answers, while the page is open
CAPTURES_CHANGED = "vlp-captures"  # the client event after an action that made a capture

# Panels of the page: the template each is drawn by (its element id is "panel-<name>").
PANELS = {
    "connection": "portal/detection_connection.html",
    "fetch": "portal/detection_fetch.html",
    "camera": "portal/detection_camera.html",
    "drive": "portal/detection_drive.html",
    "upload": "portal/detection_upload.html",
    "latest": "portal/detection_latest.html",
    "gallery": "portal/detection_gallery.html",
}


@dataclass
class Outcome:
    """What an action did: the panel it belongs to, its (bound) forms, a note, whether it succeeded."""

    panel: str
    forms: dict = field(default_factory=dict)
    note: str = ""
    ok: bool = True
    captures_changed: bool = False


# --- the page


@testbed_page
def detection(request, place: Place):
    if request.method == "POST":
        return _act(request, place)
    return render(request, "portal/detection.html", _context(request, place, check=request.GET.get("check") == "1"))


@testbed_page
def detection_fragment(request, place: Place, fragment: str):
    """One part of the page, for htmx: ``latest`` (204 while nothing changed), ``gallery``,
    ``fetch``, ``robot-meta`` (its address, last fetch and error) and ``robot`` (asks the robot
    whether it answers)."""
    if fragment == "latest":
        latest = _latest(place)
        token = _token(latest)
        if request.GET.get("known") == token:
            return HttpResponse(status=204)
        return render(request, PANELS["latest"], {"place": place, **_latest_context(latest, pinned=False)})
    if fragment == "gallery":
        return render(request, PANELS["gallery"], {"place": place, **_gallery_context(request, place)})
    if fragment == "robot-meta":
        robot = Robot.objects.filter(testbed=place.testbed).first()
        return render(request, "portal/detection_robot_meta.html", {"place": place, "robot": robot})
    if fragment == "fetch":
        return render(request, PANELS["fetch"], _context(request, place))
    if fragment == "robot":
        context = {**_context(request, place, check=True), "recheck_s": ROBOT_RECHECK_S}
        response = render(request, "portal/detection_robot_state.html", context)
        if request.GET.get("camera") == "1" and context["status"]["answers"]:
            # The camera form, filled in with what the robot has now (out of band: its own panel).
            camera = render(request, PANELS["camera"], {**context, "oob": True})
            response.content += camera.content
        return response
    raise Http404("No such part of the page.")


def _context(request, place: Place, *, forms: dict | None = None, notes: dict | None = None, check=False) -> dict:
    robot = Robot.objects.filter(testbed=place.testbed).first()
    status = _status(robot, check)
    forms = forms or {}
    pinned = _pinned(request, place)
    latest = pinned or _latest(place)
    return {
        "place": place,
        "robot": robot,
        "status": status,
        "page_url": reverse("portal:detection", kwargs={"slug": place.testbed.slug}),
        "robot_form": forms.get("robot") or RobotForm(initial=_robot_initial(robot)),
        "fetch_form": forms.get("fetch") or FetchForm(),
        "periodic_form": forms.get("periodic")
        or PeriodicForm(initial={"period_s": robot.fetch_period_s} if robot and robot.fetch_period_s else None),
        "camera_form": forms.get("camera") or CameraForm(initial=status.get("camera")),
        "drive_form": forms.get("drive") or DriveForm(),
        "upload_form": forms.get("upload") or UploadForm(),
        "stop_error": forms.get("stop_error", ""),
        "directions": [(d, DIRECTION_LABELS[d]) for d in ("forward", "left", "stop", "right", "backward")],
        "rotations": [(d, DIRECTION_LABELS[d]) for d in ("rotate_left", "rotate_right")],
        "notes": notes or {},
        **_latest_context(latest, pinned=pinned is not None),
        **_gallery_context(request, place),
    }


def _robot_initial(robot: Robot | None) -> dict | None:
    return {"base_url": robot.base_url, "height_m": robot.height_m} if robot else None


def _status(robot: Robot | None, check: bool) -> dict:
    """Whether the robot answers: only asked when ``check`` (a page render does not wait for a robot)."""
    if robot is None:
        return {"checked": False, "answers": False, "text": "No robot yet: a manager sets its address."}
    if not check:
        return {"checked": False, "answers": False, "text": "Not checked yet."}
    try:
        camera = services.probe_robot(robot)
    except RobotError as exc:
        return {"checked": True, "answers": False, "text": str(exc)}
    # The robot's own figures, as it sent them (the client checks the keys, not the types).
    c = camera
    shown = f"Camera at {c['width']}×{c['height']} px, exposure {c['exposure_us']} µs, gain {c['gain']}."
    return {"checked": True, "answers": True, "camera": camera, "text": shown}


# --- the latest capture and the gallery


def _captures(place: Place):
    return Capture.objects.filter(testbed=place.testbed).select_related("created_by")


def _latest(place: Place) -> Capture | None:
    return _captures(place).first()


def _pinned(request, place: Place) -> Capture | None:
    """The capture picked in the gallery (``?capture=<id>``), if any."""
    raw = request.GET.get("capture", "")
    if not raw.isdigit():
        return None
    return _captures(place).filter(pk=int(raw)).first()


def _token(capture: Capture | None) -> str:
    """What the latest panel shows, in a word: a new capture or a changed state changes it."""
    return f"{capture.pk}-{capture.state}" if capture else "none"


def image_url(capture: Capture, kind: str) -> str | None:
    """The API's URL of a capture's stored image (served by its sniffed type only), or None."""
    if not getattr(capture, kind):
        return None
    return reverse("capture-image", kwargs={"slug": capture.testbed.slug, "pk": capture.pk, "kind": kind})


def _latest_context(capture: Capture | None, *, pinned: bool) -> dict:
    return {
        "latest": _shown(capture) if capture else None,
        "latest_token": _token(capture),
        "pinned": pinned,
        "poll_s": LIVE_POLL_S,
    }


def _shown(capture: Capture) -> dict:
    """A capture as the page shows it: its image, the nodes found and the pose, as text."""
    result = capture.result or {}
    rows = []
    for detection in result.get("detections", []):
        fingerprint = detection.get("fingerprint") or {}
        u, v = detection.get("center", (None, None))
        rows.append(
            {
                "node": detection.get("node"),
                "modulation": fingerprint.get("modulation"),
                "frequency_hz": fingerprint.get("frequency_hz"),
                "duty_pct": None if fingerprint.get("duty_cycle") is None else 100 * fingerprint["duty_cycle"],
                "u": u,
                "v": v,
                "radius": detection.get("radius"),
                "score": detection.get("score"),
            }
        )
    pose = result.get("pose")
    if pose:
        pose = {**pose, "yaw_deg": math.degrees(pose["yaw"])}
    annotated = image_url(capture, "annotated")
    frame = image_url(capture, "frame")
    return {
        "capture": capture,
        "image_url": annotated or frame,
        "annotated": bool(annotated),
        "frame_url": frame,
        "rows": rows,
        "identified": sum(1 for row in rows if row["node"]),
        "pose": pose,
        "height_m": (capture.camera or {}).get("height_m"),
        "size": (result.get("width"), result.get("height")) if result else None,
    }


def _gallery_context(request, place: Place) -> dict:
    paginator = Paginator(_captures(place).select_related("testbed"), GALLERY_PAGE_SIZE)
    page = paginator.get_page(request.GET.get("page"))
    items = [
        {"capture": capture, "thumb_url": image_url(capture, "annotated") or image_url(capture, "frame")}
        for capture in page
    ]
    return {"gallery": page, "gallery_items": items}


# --- actions


def _act(request, place: Place):
    action = ACTIONS.get(request.POST.get("action", ""))
    if action is None:
        return HttpResponseBadRequest("Unknown action.")
    role, handler = action
    if not place.holds(role):
        raise PermissionDenied(place.reason(role))
    outcome = handler(request, place)
    notes = {outcome.panel: outcome.note} if outcome.note else {}
    if request.htmx:
        if outcome.panel == "drive":
            # Only the drive panel's answer line: the panel keeps its focus and speed.
            context = {"note": outcome.note, "form": outcome.forms.get("drive")}
            response = render(request, "portal/detection_drive_result.html", context)
        else:
            context = _context(request, place, forms=outcome.forms, notes=notes)
            response = render(request, PANELS[outcome.panel], context)
        if outcome.captures_changed:
            trigger_client_event(response, CAPTURES_CHANGED)
        return response
    if outcome.ok:
        messages.success(request, outcome.note)
        return redirect(f"{reverse('portal:detection', kwargs={'slug': place.testbed.slug})}#panel-{outcome.panel}")
    context = _context(request, place, forms=outcome.forms)
    return render(request, "portal/detection.html", context, status=400)


def _field_errors(form, exc: ValidationError) -> None:
    """A service's ValidationError beside the field it names (or above the form)."""
    if hasattr(exc, "error_dict"):
        for name, errors in exc.message_dict.items():
            form.add_error(name if name in form.fields else None, errors)
    else:
        form.add_error(None, exc.messages)


def _robot_answer(exc: RobotError) -> str:
    return f"The robot did not answer as expected: {exc}"


def _set_robot(request, place: Place) -> Outcome:
    form = RobotForm(request.POST)
    if form.is_valid():
        try:
            robot = services.set_robot(
                place.testbed,
                base_url=form.cleaned_data["base_url"],
                height_m=form.cleaned_data["height_m"],
                user=request.user,
            )
        except ValidationError as exc:
            _field_errors(form, exc)
        else:
            return Outcome("connection", note=f"Robot address set to {robot.base_url}.")
    return Outcome("connection", {"robot": form}, ok=False)


def _after_capture(form, capture: Capture, panel: str, key: str) -> Outcome:
    """A capture was made; a worker that already ran it (eager) may have failed it: say why, beside the form."""
    capture.refresh_from_db()
    if capture.state == "failed":
        form.add_error(None, f"Capture #{capture.pk} failed: {capture.reason}")
        return Outcome(panel, {key: form}, ok=False, captures_changed=True)
    done = "done" if capture.state == "done" else "queued; it appears below when detected"
    return Outcome(panel, note=f"Capture #{capture.pk} {done}.", captures_changed=True)


def _fetch(request, place: Place) -> Outcome:
    form = FetchForm(request.POST)
    if form.is_valid():
        try:
            capture = services.create_robot_capture(
                testbed=place.testbed, user=request.user, detector=form.cleaned_data["detector"]
            )
        except RobotError as exc:
            form.add_error(None, str(exc))
        else:
            return _after_capture(form, capture, "fetch", "fetch")
    return Outcome("fetch", {"fetch": form}, ok=False)


def _periodic_start(request, place: Place) -> Outcome:
    form = PeriodicForm(request.POST)
    if form.is_valid():
        try:
            robot = services.robot_of(place.testbed)
            robot = services.start_periodic(robot, form.cleaned_data["period_s"], user=request.user)
        except RobotError as exc:
            form.add_error("period_s", str(exc))
        except ValidationError as exc:
            _field_errors(form, exc)
        else:
            return Outcome("fetch", note=f"Fetching a frame every {robot.fetch_period_s:g} s.")
    return Outcome("fetch", {"periodic": form}, ok=False)


def _periodic_stop(request, place: Place) -> Outcome:
    try:
        services.stop_periodic(services.robot_of(place.testbed), user=request.user)
    except RobotError as exc:
        return Outcome("fetch", {"stop_error": str(exc)}, ok=False)
    return Outcome("fetch", note="Periodic fetching stopped.")


def _camera(request, place: Place) -> Outcome:
    form = CameraForm(request.POST)
    if form.is_valid():
        try:
            answer = services.set_camera_settings(services.robot_of(place.testbed), form.settings(), user=request.user)
        except RobotError as exc:
            form.add_error(None, _robot_answer(exc))
        else:
            now = ", ".join(f"{key} {value:g}" for key, value in answer.items())
            return Outcome("camera", note=f"Camera settings now in force: {now}.")
    return Outcome("camera", {"camera": form}, ok=False)


def _drive(request, place: Place) -> Outcome:
    form = DriveForm(request.POST)
    if form.is_valid():
        command = form.cleaned_data
        try:
            services.drive_robot(services.robot_of(place.testbed), **command, user=request.user)
        except RobotError as exc:
            form.add_error(None, _robot_answer(exc))
        else:
            label = DIRECTION_LABELS[command["direction"]]
            return Outcome(
                "drive", note=f"{label} at {command['speed']:.0%} for {command['duration_ms']} ms: the robot answered."
            )
    return Outcome("drive", {"drive": form}, ok=False)


def _upload(request, place: Place) -> Outcome:
    form = UploadForm(request.POST, request.FILES)
    if form.is_valid():
        data = form.cleaned_data
        upload = data["frame"]
        try:
            capture = services.create_upload_capture(
                testbed=place.testbed,
                user=request.user,
                data=upload.read(),
                filename=upload.name,
                camera={key: data.get(key) for key in services.CAMERA_FIELDS},
                detector=data["detector"],
            )
        except ImageError as exc:
            form.add_error("frame", str(exc))
        else:
            return _after_capture(form, capture, "upload", "upload")
    return Outcome("upload", {"upload": form}, ok=False)


# action → (the role it needs, its handler)
ACTIONS = {
    "robot": (Role.MANAGER, _set_robot),
    "fetch": (Role.OPERATOR, _fetch),
    "periodic_start": (Role.OPERATOR, _periodic_start),
    "periodic_stop": (Role.OPERATOR, _periodic_stop),
    "camera": (Role.OPERATOR, _camera),
    "drive": (Role.OPERATOR, _drive),
    "upload": (Role.OPERATOR, _upload),
}
