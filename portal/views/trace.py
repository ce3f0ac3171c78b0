"""The trace page (thesis 5.6, "system trace"): the testbed's events, newest first, filterable.

The first page is rendered by the server with the API's own filters (``TraceFilter``:
``level``, ``kind`` prefix), so filtering works without JavaScript; trace.js then puts
live events (the page's "vlp:trace" events) on top, honouring the same filters, and
"load older" asks this view for the page before the oldest row shown (``before``).
"""

from __future__ import annotations

from django.db.models import Q
from django.shortcuts import render
from django.utils.http import urlencode

from portal.access import Place, testbed_page
from vlp_site.trace.api.filters import TraceFilter
from vlp_site.trace.choices import Level
from vlp_site.trace.models import TraceEvent

PAGE_SIZE = 50  # events per server-rendered page ("load older" asks for the next)
MAX_ROWS = 500  # the page keeps at most this many rows; trace.js drops the oldest beyond


def events_of(place: Place):
    """The testbed's events, newest first: the queryset of the API's trace list, for one testbed."""
    return TraceEvent.objects.filter(testbed=place.testbed).select_related("testbed", "actor").order_by("-time", "-pk")


def _before(queryset, place: Place, value: str):
    """Events older than event ``value`` (its id), in the order of the list; None for a bad id."""
    if not value.isdigit():
        return None
    anchor = TraceEvent.objects.filter(testbed=place.testbed, pk=int(value)).values("time", "pk").first()
    if anchor is None:
        return None
    return queryset.filter(Q(time__lt=anchor["time"]) | Q(time=anchor["time"], pk__lt=anchor["pk"]))


@testbed_page
def trace(request, place: Place):
    params = {key: request.GET.get(key, "") for key in ("level", "kind")}
    filters = TraceFilter({key: value for key, value in params.items() if value}, queryset=events_of(place))
    errors = {}
    events = []
    if filters.is_valid():
        queryset = filters.qs
        before = request.GET.get("before", "")
        if before:
            queryset = _before(queryset, place, before)
            if queryset is None:
                errors["before"] = [f"There is no event {before} in this trace."]
        if queryset is not None:
            events = list(queryset[: PAGE_SIZE + 1])
    else:
        errors = {field: [str(message) for message in messages] for field, messages in filters.errors.items()}
    more = len(events) > PAGE_SIZE
    events = events[:PAGE_SIZE]
    context = {
        "place": place,
        "events": events,
        "params": params,
        "errors": errors,
        "levels": Level.choices,
        "older_url": (
            "?" + urlencode({**{key: value for key, value in params.items() if value}, "before": events[-1].pk})
            if more and events
            else ""
        ),
        "is_older_page": bool(request.GET.get("before")),
        "page_size": PAGE_SIZE,
        "max_rows": MAX_ROWS,
    }
    if request.htmx and request.GET.get("before"):
        return render(request, "portal/_trace_rows.html", context)
    return render(request, "portal/trace.html", context)
