from django.shortcuts import render

from portal.access import Place, testbed_page


@testbed_page
def overview(request, place: Place):
    """The testbed at a glance: its nodes on the room's plan."""
    nodes = place.testbed.nodes.filter(retired_at__isnull=True).order_by("name")
    return render(request, "portal/overview.html", {"place": place, "nodes": nodes})
