from django.shortcuts import render

from detection.services import recent_poses
from nodes.access import role_in, visible_testbeds_with_role
from nodes.models import Node
from portal.access import Place, testbed_page
from portal.node_states import BATTERY_LOW_MV, STATES_PER_REQUEST, node_rows, states_of
from portal.room_map import Pose, room_map

TRAIL_POSES = 20  # the robot's trail on the map: its poses of this many latest captures
UNPLACED_SHOWN = 50  # nodes without x, y listed under the map; the nodes page has them all


@testbed_page
def overview(request, place: Place):
    """The testbed at a glance: its nodes on the ceiling's plan with their lights and health, the robot's
    recent trail, and the testbeds you belong to. An htmx request gets the map alone (a live page's
    refresh when nodes were added or retired)."""
    in_service = Node.objects.filter(testbed=place.testbed, retired_at__isnull=True)
    states = states_of(node_rows(in_service.order_by("name", "pk")), among=in_service)
    poses = [Pose(p["x"], p["y"], p["yaw"], p["at"], p["capture"]) for p in recent_poses(place.testbed, TRAIL_POSES)]
    unplaced = [s for s in states if s.node.x is None or s.node.y is None]
    context = {
        "place": place,
        "map": room_map(place.testbed.slug, states, poses),
        "counts": _counts(states),
        "unplaced": unplaced[:UNPLACED_SHOWN],
        "unplaced_more": max(len(unplaced) - UNPLACED_SHOWN, 0),
        "robot": poses[-1] if poses else None,
        "trail_poses": TRAIL_POSES,
        "battery_low_mv": BATTERY_LOW_MV,
        "states_per_request": STATES_PER_REQUEST,
    }
    if request.htmx:
        return render(request, "portal/_overview_map.html", context)
    context["testbeds"] = [
        {"testbed": testbed, "role": role_in(request.user, testbed)}
        for testbed in visible_testbeds_with_role(request.user).order_by("name")
    ]
    return render(request, "portal/overview.html", context)


def _counts(states) -> dict:
    return {
        "nodes": len(states),
        "lit": sum(s.light == "lit" for s in states),
        "off": sum(s.light == "off" for s in states),
        "unknown": sum(s.light == "unknown" for s in states),
        "pending": sum(s.pending is not None for s in states),
        "silent": sum(s.seen != "recent" for s in states),
        "battery_low": sum(s.battery_low for s in states),
    }
