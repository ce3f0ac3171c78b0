"""Infrastructure configuration: plan lights for one node or several in order, preview what the
planning service would do, submit, and follow every node's row to the node (or cancel).

Everything works as plain form posts; the page's script (configure.js) adds drag-and-drop and
keyboard ordering, and moves the rows live on the "vlp:trace" events of live.js. The preview is
an htmx fragment fetched as the person types. Every action calls ``configs.services``, as the
REST API does.
"""

from __future__ import annotations

from django.contrib import messages
from django.db.models import Prefetch
from django.shortcuts import get_object_or_404, redirect, render
from django.urls import reverse
from django.views.decorators.http import require_GET, require_http_methods, require_POST

from configs import pacing, services
from configs.choices import PENDING_STATES, State
from configs.models import Configuration, NodeConfiguration
from portal.access import Place, testbed_page
from portal.forms.configure import ConfigurationForm

# How many of the testbed's latest configurations the page follows.
CONFIGURATIONS_SHOWN = 5
# Seconds between polls of the rows fragment while rows are on their way and the live link is down.
ROWS_POLL_S = 5


@testbed_page
@require_http_methods(["GET", "POST"])
def configure(request, place: Place):
    """The page; a POST submits a configuration (operators and managers)."""
    nodes = _testbed_nodes(place)
    if request.method == "POST":
        form = ConfigurationForm(request.POST, testbed_nodes=nodes)
        if not place.can_operate:
            return _page(request, place, form, status=403, refused=place.operate_reason)
        if not form.is_valid():
            return _page(request, place, form)
        try:
            configuration = services.create_configuration(
                testbed=place.testbed, user=request.user, note=form.cleaned_data["note"], **form.plan_kwargs()
            )
        except services.PlanningError as exc:
            return _page(request, place, form, service_errors=exc.errors)
        count = len(configuration.saved_rows)
        messages.success(request, f"Configuration #{configuration.pk} queued for {count} node(s).")
        url = reverse("portal:configure", kwargs={"slug": place.testbed.slug})
        return redirect(f"{url}#configuration-{configuration.pk}")
    return _page(request, place, ConfigurationForm(testbed_nodes=nodes))


@testbed_page
@require_POST
def preview(request, place: Place):
    """The htmx fragment: what the planning service would do with the form as it stands.

    Saves nothing, so every member may look; errors go beside their fields (out-of-band swaps)."""
    form = ConfigurationForm(request.POST, testbed_nodes=_testbed_nodes(place))
    plan = None
    if form.is_valid():
        plan = services.plan_configuration(testbed=place.testbed, **form.plan_kwargs())
    errors = form.errors_by_field(plan.errors if plan is not None else None)
    return render(
        request, "portal/configure_preview.html", {"place": place, "plan": plan, "errors": errors, "oob": True}
    )


@testbed_page
@require_GET
def rows(request, place: Place):
    """The htmx fragment of the configurations being followed (the live rows' fallback)."""
    return render(request, "portal/configure_rows.html", _rows_context(place))


@testbed_page
@require_POST
def cancel(request, place: Place, pk: int):
    """Cancel a configuration's queued rows (operators and managers)."""
    configuration = get_object_or_404(Configuration, pk=pk, testbed=place.testbed)
    url = reverse("portal:configure", kwargs={"slug": place.testbed.slug})
    if not place.can_operate:
        return _page(
            request,
            place,
            ConfigurationForm(testbed_nodes=_testbed_nodes(place)),
            status=403,
            refused=place.operate_reason,
        )
    result = services.cancel_configuration(configuration, user=request.user)
    if result.cancelled:
        going_on = f"; {result.on_their_way} already on their way go on" if result.on_their_way else ""
        messages.success(request, f"Configuration #{pk}: {result.cancelled} queued downlink(s) cancelled{going_on}.")
    else:
        messages.info(request, f"Configuration #{pk}: nothing was still queued; nothing to cancel.")
    return redirect(f"{url}#configuration-{pk}")


# --- helpers


def _testbed_nodes(place: Place):
    return list(place.testbed.nodes.filter(retired_at__isnull=True).order_by("name", "pk"))


def _page(request, place, form, *, service_errors=None, status=200, refused=""):
    plan = None
    if form.is_bound and form.is_valid() and not refused:
        plan = services.plan_configuration(testbed=place.testbed, **form.plan_kwargs())
        service_errors = service_errors or plan.errors
    # What each node shows, or is about to: two queries, tuples rather than model instances.
    lights = services.lights_of(place.testbed.nodes.filter(retired_at__isnull=True))
    for node in form.testbed_nodes:
        light = lights.get(node.pk)
        intended = light and (light.pending or light.current)
        node.intended_light = intended.describe_light() if intended else ""
    context = {
        "place": place,
        "form": form,
        "plan": plan,
        "errors": form.errors_by_field(service_errors),
        "refused": refused,
        **_rows_context(place),
    }
    return render(request, "portal/configure.html", context, status=status)


def _rows_context(place: Place) -> dict:
    ordered = NodeConfiguration.objects.select_related("node").order_by("position", "pk")
    configurations = list(
        Configuration.objects.filter(testbed=place.testbed)
        .select_related("created_by")
        .prefetch_related(Prefetch("node_configurations", queryset=ordered))
        .order_by("-created_at", "-pk")[:CONFIGURATIONS_SHOWN]
    )
    followed = []
    for configuration in configurations:
        node_rows = list(configuration.node_configurations.all())
        counts = {state: 0 for state in State.values}
        for row in node_rows:
            counts[row.state] += 1
        followed.append(
            {
                "configuration": configuration,
                "rows": node_rows,
                "counts": counts,
                "pending": sum(counts[state] for state in PENDING_STATES),
                "queued": counts[State.QUEUED],
                "expected_completion": pacing.expected_completion(node_rows),
            }
        )
    return {
        "place": place,
        "followed": followed,
        "any_pending": any(entry["pending"] for entry in followed),
        "poll_s": ROWS_POLL_S,
    }
