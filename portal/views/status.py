"""The status indicators of every page: the MQTT broker, the network server and the robot.

Rendered into the page by ``{% status_indicator %}`` (portal.templatetags.portal_status),
so they work without JavaScript; the page then asks ``status_fragment`` again every
``POLL_S`` seconds (htmx) and at once when the trace reports a broker change
(status.js). Each light has a word, a shape and a colour, and its details (since when,
the listeners' state; the broker's address for staff) in a disclosure.
"""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass, field

from django.conf import settings
from django.contrib.auth.decorators import login_required
from django.db.models import Max
from django.http import HttpResponse
from django.shortcuts import render
from django.urls import reverse

from detection.models import Robot
from detection.services import check_robot
from nodes.network_servers import NetworkServerError, get_network_server
from portal.access import Place, testbed_page
from vlp_site.mqtt import status as broker_status

POLL_S = 2  # how often an open page asks for the indicators again
LISTENERS_SHOWN = 5  # the newest heartbeats; older ones are long gone listeners

NETWORK_SERVER_NAMES = {"virtual": "virtual network server", "chirpstack": "ChirpStack", "tts": "The Things Stack"}

# tone → the shape shown beside the word (never the colour alone)
SYMBOLS = {"ok": "●", "bad": "▲", "idle": "○"}


@dataclass
class Light:
    key: str  # broker, network-server, robot
    label: str
    state: str  # the word shown
    tone: str  # ok, bad or idle
    since: dt.datetime | None = None
    details: list[tuple[str, str]] = field(default_factory=list)
    listeners: list[dict] = field(default_factory=list)

    @property
    def symbol(self) -> str:
        return SYMBOLS[self.tone]


def _time(value) -> dt.datetime | None:
    if value is None or isinstance(value, dt.datetime):
        return value
    return dt.datetime.fromisoformat(value)


def _when(value) -> str:
    moment = _time(value)
    if moment is None:
        return "never"
    return moment.astimezone(dt.UTC).strftime("%Y-%m-%d %H:%M:%S UTC")


def broker_light(user) -> tuple[Light, str]:
    """The broker's light, and its state word (which the network server's light depends on)."""
    summary = broker_status.summary(staff=user.is_staff)
    state = summary["state"]
    tone = "ok" if state == "connected" else "bad"
    details = []
    if summary["url"]:
        details.append(("Broker address", summary["url"]))
    listeners = [
        {
            **entry,
            "since_text": _when(entry["since"]),
            "heartbeat_text": _when(entry["heartbeat_at"]),
        }
        for entry in summary["listeners"][:LISTENERS_SHOWN]
    ]
    if not listeners:
        details.append(("Listeners", "none has ever reported"))
    light = Light("broker", "Broker", state, tone, _time(summary["since"]), details, listeners)
    return light, state


def network_server_light(place: Place, broker_state: str) -> Light:
    """The platform hears the network server only through the broker: what the listener last heard."""
    name = NETWORK_SERVER_NAMES.get(settings.NETWORK_SERVER, settings.NETWORK_SERVER)
    details = [("Network server", name)]
    try:
        details.append(("Application", get_network_server().application_id(place.testbed)))
    except NetworkServerError as exc:
        details.append(("Problem", str(exc)))
        return Light("network-server", "Network server", "not configured", "bad", None, details)
    heard = place.testbed.nodes.filter(retired_at__isnull=True).aggregate(last=Max("last_seen_at"))["last"]
    details.append(("Last heard from a node", _when(heard)))
    if broker_state == "connected":
        return Light("network-server", "Network server", "listening", "ok", heard, details)
    details.append(("Why", "its events reach the platform through the broker, which is not connected"))
    return Light("network-server", "Network server", "unreachable", "bad", None, details)


def robot_light(place: Place) -> Light:
    robot = Robot.objects.filter(testbed=place.testbed).first()
    if robot is None:
        return Light("robot", "Robot", "none set", "idle", None, [("Robot", "this testbed has no robot address")])
    check = check_robot(robot)
    details = [("Address", robot.base_url), ("Checked", _when(_epoch(check.checked_at)))]
    if check.detail:
        details.append(("Answer", check.detail))
    if robot.last_fetch_at:
        details.append(("Last frame fetched", _when(robot.last_fetch_at)))
    if robot.last_error:
        details.append(("Last fetch error", robot.last_error))
    tone = {"answers": "ok", "no answer": "bad"}.get(check.state, "idle")
    return Light("robot", "Robot", check.state, tone, None, details)


def _epoch(value: float | None) -> dt.datetime | None:
    return None if value is None else dt.datetime.fromtimestamp(value, dt.UTC)


def lights(user, place: Place | None) -> list[Light]:
    """The indicators ``user`` may see: the broker's for members of any testbed and staff;
    on a testbed's page also its network server and robot."""
    # On a testbed's page the user is a member (or staff) already: no need to ask again.
    if place is None and not broker_status.visible_to(user):
        return []
    broker, state = broker_light(user)
    if place is None:
        return [broker]
    return [broker, network_server_light(place, state), robot_light(place)]


def indicator_context(user, place: Place | None) -> dict:
    found = lights(user, place) if user.is_authenticated else []
    if place is not None:
        poll_url = reverse("portal:status", kwargs={"slug": place.testbed.slug})
    else:
        poll_url = reverse("portal:status_home")
    return {"lights": found, "poll_url": poll_url, "poll_s": POLL_S, "staff": user.is_staff}


@testbed_page
def status_fragment(request, place: Place):
    """The indicators of one testbed's pages, for the page's polling."""
    return render(request, "portal/_status_lights.html", indicator_context(request.user, place))


@login_required
def status_home_fragment(request):
    """The indicators of pages that name no testbed (the home page)."""
    context = indicator_context(request.user, None)
    if not context["lights"]:
        return HttpResponse("")
    return render(request, "portal/_status_lights.html", context)
