"""The node inventory: the list with search and filters, adding and creating nodes, retiring and
purging them (each confirmed first), and each node's page with its lights, health and history.

Every change goes through ``nodes.services``, as the REST API's do; a refusal comes back beside
the field it names, in the service's words.
"""

from __future__ import annotations

from django import forms
from django.contrib import messages
from django.core.exceptions import PermissionDenied, ValidationError
from django.core.paginator import Paginator
from django.db.models import Q
from django.http import Http404, JsonResponse
from django.shortcuts import redirect, render
from django.urls import reverse
from django.views.decorators.http import require_GET, require_http_methods, require_POST

from configs.models import NodeConfiguration
from nodes import services
from nodes.api.filters import search_nodes
from nodes.eui import normalize_eui
from nodes.models import Node
from nodes.network_servers import NetworkServerUnavailable
from portal.access import Place, testbed_page
from portal.forms.nodes import CREATE, DevEUIForm, NodeEditForm, NodeForm, PurgeForm
from portal.node_states import BATTERY_LOW_MV, STATES_PER_REQUEST, states_of

NODES_PER_PAGE = 100
HISTORY_PER_PAGE = 50
IN_SERVICE, RETIRED, ALL = "in-service", "retired", "all"


class NodeFilterForm(forms.Form):
    q = forms.CharField(
        label="Search", required=False, max_length=100, help_text="A name or a DevEUI, in any spelling."
    )
    status = forms.ChoiceField(
        label="Status",
        required=False,
        choices=[(IN_SERVICE, "In service"), (RETIRED, "Retired"), (ALL, "All")],
    )
    enabled = forms.ChoiceField(
        label="Enabled", required=False, choices=[("", "Enabled or not"), ("true", "Enabled"), ("false", "Disabled")]
    )


def _must_manage(place: Place) -> None:
    if not place.can_manage:
        raise PermissionDenied(place.manage_reason)


def _listing(request, place: Place):
    filters = NodeFilterForm(request.GET or None)
    wanted = filters.cleaned_data if filters.is_valid() else {}
    found = Node.objects.filter(testbed=place.testbed)
    status = wanted.get("status") or IN_SERVICE
    if status != ALL:
        found = found.filter(retired_at__isnull=status == IN_SERVICE)
    if wanted.get("enabled"):
        found = found.filter(enabled=wanted["enabled"] == "true")
    text = (wanted.get("q") or "").strip()
    if text:
        try:  # a whole DevEUI, however it is spelt (dashes, colons, spaces, upper case)
            found = found.filter(Q(dev_eui=normalize_eui(text)) | Q(name__icontains=text))
        except ValidationError:
            found = search_nodes(found, text.replace(",", " ").split())
    page = Paginator(found.order_by("name", "pk"), NODES_PER_PAGE).get_page(request.GET.get("page"))
    query = request.GET.copy()
    query.pop("page", None)
    return {
        "filters": filters,
        "page": page,
        "rows": _rows(place, states_of(page.object_list)),
        "query": query.urlencode(),
        "filtered": bool(text or status != IN_SERVICE or wanted.get("enabled")),
    }


def _rows(place: Place, states) -> list[dict]:
    """The list's rows with their links and position worked out here: a template's ``{% url %}`` and
    ``floatformat`` cost a hundred rows tens of milliseconds."""
    base = reverse("portal:nodes", kwargs={"slug": place.testbed.slug})
    rows = []
    for state in states:
        node = state.node
        url = f"{base}{node.dev_eui}/"
        rows.append(
            {
                "state": state,
                "node": node,
                "url": url,
                "action_url": f"{url}{'purge' if node.retired_at else 'retire'}/",
                "position": _position(node),
            }
        )
    return rows


def _position(node: Node) -> str:
    if node.x is None or node.y is None:
        return ""
    return ", ".join(f"{round(value, 2):g}" for value in (node.x, node.y, node.z) if value is not None)


def _nodes_page(request, place: Place, *, retire_form=None, status=200):
    context = {
        "place": place,
        "retire_form": retire_form or DevEUIForm(),
        "battery_low_mv": BATTERY_LOW_MV,
        "states_per_request": STATES_PER_REQUEST,
        **_listing(request, place),
    }
    if request.htmx and status == 200:
        return render(request, "portal/_node_list.html", context)
    return render(request, "portal/nodes.html", context, status=status)


@testbed_page
@require_GET
def nodes(request, place: Place):
    """The inventory, ``NODES_PER_PAGE`` a page; an htmx request (a filter, a live refresh) gets the list alone."""
    return _nodes_page(request, place)


@testbed_page
@require_http_methods(["GET", "POST"])
def node_create(request, place: Place):
    """GET: the form; POST (managers): create the node in the network server and the inventory, or add
    it to the inventory only. The AppKey is never rendered back, not even beside an error."""
    form, status = NodeForm(), 200
    if request.method == "POST":
        _must_manage(place)
        form, status = NodeForm(request.POST), 400
        if form.is_valid():
            fields = form.node_fields()
            try:
                if form.cleaned_data["mode"] == CREATE:
                    node = services.create_node(
                        testbed=place.testbed, user=request.user, app_key=form.cleaned_data["app_key"], **fields
                    )
                    done = "created in the network server and added"
                else:
                    node = services.add_node(testbed=place.testbed, user=request.user, **fields)
                    done = "added"
            except ValidationError as exc:
                form.add_service_errors(exc)
            except NetworkServerUnavailable as exc:
                form.add_error("mode", f"{exc} Nothing was changed.")
            else:
                messages.success(request, f"Node {node.name} ({node.dev_eui}) {done}.")
                return redirect("portal:node", slug=place.testbed.slug, dev_eui=node.dev_eui)
    return render(request, "portal/node_add.html", {"place": place, "form": form}, status=status)


@testbed_page
@require_GET
def node_retire_lookup(request, place: Place):
    """Retire a node named by its DevEUI: on to its confirmation, or the reason beside the field."""
    form = DevEUIForm(request.GET)
    if form.is_valid():
        try:
            dev_eui = normalize_eui(form.cleaned_data["dev_eui"])
        except ValidationError as exc:
            form.add_error("dev_eui", exc)
        else:
            node = Node.objects.filter(testbed=place.testbed, dev_eui=dev_eui).first()
            if node is None:
                form.add_error("dev_eui", f"No node {dev_eui} in {place.testbed.name}.")
            elif node.retired_at:
                form.add_error("dev_eui", f"{node.name} ({dev_eui}) is retired already.")
            else:
                return redirect("portal:node-retire", slug=place.testbed.slug, dev_eui=dev_eui)
    return _nodes_page(request, place, retire_form=form, status=400)


def _node(place: Place, dev_eui: str) -> Node:
    try:
        dev_eui = normalize_eui(dev_eui)
    except ValidationError:
        raise Http404("No such node.") from None
    node = Node.objects.filter(testbed=place.testbed, dev_eui=dev_eui).first()
    if node is None:
        raise Http404("No such node.")
    return node


def _node_or_canonical(request, place: Place, dev_eui: str, view: str):
    """The node, or a redirect to its URL with the DevEUI as stored (``70-B3-…`` → ``70b3…``)."""
    node = _node(place, dev_eui)
    if node.dev_eui != dev_eui:
        url = reverse(f"portal:{view}", kwargs={"slug": place.testbed.slug, "dev_eui": node.dev_eui})
        return node, redirect(f"{url}?{request.GET.urlencode()}" if request.GET else url)
    return node, None


@testbed_page
@require_GET
def node(request, place: Place, dev_eui: str):
    """One node: its settings, its lights, its alive telemetry and its configuration history."""
    node, moved = _node_or_canonical(request, place, dev_eui, "node")
    if moved:
        return moved
    return _node_page(request, place, node)


def _node_page(request, place: Place, node: Node, *, form=None, status=200):
    history = NodeConfiguration.objects.filter(node=node).order_by("-queued_at", "-pk")
    context = {
        "place": place,
        "node": node,
        "state": states_of([node])[0],
        "history": Paginator(history, HISTORY_PER_PAGE).get_page(request.GET.get("page")),
        "form": form or NodeEditForm.of(node),
        "battery_low_mv": BATTERY_LOW_MV,
        "states_per_request": STATES_PER_REQUEST,
    }
    if request.htmx and status == 200:
        return render(request, "portal/_node_live.html", context)
    return render(request, "portal/node.html", context, status=status)


@testbed_page
@require_POST
def node_edit(request, place: Place, dev_eui: str):
    """Change a node's settings (managers); a retired node stays as it was."""
    _must_manage(place)
    node = _node(place, dev_eui)
    form = NodeEditForm(request.POST, prefix="edit")
    if node.retired_at:
        form.add_error(None, services.RETIRED_NODE_UNCHANGED)
    elif form.is_valid():
        try:
            services.update_node(node, user=request.user, **form.cleaned_data)
        except ValidationError as exc:
            form.add_service_errors(exc)
        else:
            messages.success(request, f"Node {node.name} ({node.dev_eui}) saved.")
            return redirect("portal:node", slug=place.testbed.slug, dev_eui=node.dev_eui)
    node.refresh_from_db()  # the page shows the node as stored, the form what was typed
    return _node_page(request, place, node, form=form, status=400)


def _failure(exc: Exception) -> list[str]:
    if isinstance(exc, ValidationError):
        return exc.messages
    return [f"{exc} Nothing was changed."]


@testbed_page
@require_http_methods(["GET", "POST"])
def node_retire(request, place: Place, dev_eui: str):
    """GET: what retiring the node does, and a button to confirm; POST (managers): retire it."""
    node, moved = _node_or_canonical(request, place, dev_eui, "node-retire")
    if moved and request.method == "GET":
        return moved
    errors, status = [], 200
    if request.method == "POST":
        _must_manage(place)
        try:
            services.retire_node(node, user=request.user)
        except (ValidationError, NetworkServerUnavailable) as exc:
            errors, status = _failure(exc), 400
        else:
            messages.success(request, f"Node {node.name} ({node.dev_eui}) retired; its history is kept.")
            return redirect("portal:nodes", slug=place.testbed.slug)
    context = {"place": place, "node": node, "action": "retire", "errors": errors}
    return render(request, "portal/node_confirm.html", context, status=status)


@testbed_page
@require_http_methods(["GET", "POST"])
def node_purge(request, place: Place, dev_eui: str):
    """GET: what purging erases, with a box to tick; POST (managers, box ticked): erase the node."""
    node, moved = _node_or_canonical(request, place, dev_eui, "node-purge")
    if moved and request.method == "GET":
        return moved
    form, errors, status = PurgeForm(), [], 200
    if request.method == "POST":
        _must_manage(place)
        form = PurgeForm(request.POST)
        if form.is_valid():
            try:
                rows = services.purge_node(node, user=request.user)
            except (ValidationError, NetworkServerUnavailable) as exc:
                errors = _failure(exc)
            else:
                messages.success(request, f"Node {node.name} ({node.dev_eui}) purged with {rows} configuration row(s).")
                return redirect("portal:nodes", slug=place.testbed.slug)
        status = 400
    context = {
        "place": place,
        "node": node,
        "action": "purge",
        "form": form,
        "errors": errors,
        "history_rows": node.configurations.count(),
    }
    return render(request, "portal/node_confirm.html", context, status=status)


@testbed_page
@require_GET
def node_states(request, place: Place):
    """The states of the named nodes (``?dev_eui=…``, at most ``STATES_PER_REQUEST``) as JSON: what a
    live page asks when trace events name nodes."""
    wanted = set()
    for value in request.GET.getlist("dev_eui")[:STATES_PER_REQUEST]:
        try:
            wanted.add(normalize_eui(value))
        except ValidationError:
            continue
    found = Node.objects.filter(testbed=place.testbed, dev_eui__in=wanted) if wanted else Node.objects.none()
    states = states_of(found)
    return JsonResponse({"states": {state.node.dev_eui: state.as_json() for state in states}})
