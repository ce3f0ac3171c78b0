"""The testbed's members: everyone sees them, managers add, change and remove them.

The changes are ``nodes.services``' (the testbed keeps a manager); a refusal is shown beside
the member's role or the field that caused it. An htmx request gets the members section alone,
also after a change, so the page updates in place; without scripts every form posts and redirects.
"""

from django.contrib import messages
from django.core.exceptions import PermissionDenied, ValidationError
from django.shortcuts import get_object_or_404, redirect, render
from django.urls import reverse
from django.views.decorators.http import require_GET, require_POST
from django_htmx.http import HttpResponseClientRedirect

from nodes import services
from nodes.models import Membership
from portal.access import Place, testbed_page
from portal.forms.members import MemberAddForm, MemberRoleForm


def _render(request, place: Place, *, form=None, row_errors=None, status=200):
    memberships = (
        Membership.objects.filter(testbed=place.testbed).select_related("user").order_by("user__username", "pk")
    )
    row_errors = row_errors or {}
    context = {
        "place": place,
        "rows": [{"membership": m, "errors": row_errors.get(m.user.username, [])} for m in memberships],
        "form": form or MemberAddForm(),
        "role_choices": MemberRoleForm.base_fields["role"].choices,
    }
    if request.htmx:
        # htmx swaps only 2xx answers: a refusal comes as a 200 fragment with the message in place.
        return render(request, "portal/_members.html", context)
    return render(request, "portal/members.html", context, status=status)


def _done(request, place: Place, text: str):
    messages.success(request, text)
    if request.htmx:
        return _render(request, place)
    return redirect("portal:members", slug=place.testbed.slug)


def _must_manage(place: Place) -> None:
    if not place.can_manage:
        raise PermissionDenied(place.manage_reason)


def _membership(place: Place, username: str) -> Membership:
    return get_object_or_404(
        Membership.objects.select_related("user", "testbed"), testbed=place.testbed, user__username=username
    )


@testbed_page
@require_GET
def members(request, place: Place):
    return _render(request, place)


@testbed_page
@require_POST
def member_add(request, place: Place):
    _must_manage(place)
    form = MemberAddForm(request.POST)
    if form.is_valid():
        try:
            membership = services.add_member(
                testbed=place.testbed,
                member=form.cleaned_data["user"],
                role=form.cleaned_data["role"],
                user=request.user,
            )
        except ValidationError as exc:
            form.add_service_errors(exc)
        else:
            return _done(request, place, f"{membership.user.username} joined as {membership.role}.")
    return _render(request, place, form=form, status=400)


@testbed_page
@require_POST
def member_role(request, place: Place, username: str):
    _must_manage(place)
    membership = _membership(place, username)
    form = MemberRoleForm(request.POST)
    if not form.is_valid():
        return _render(request, place, row_errors={username: form.errors["role"]}, status=400)
    try:
        services.set_membership(
            testbed=place.testbed, member=membership.user, role=form.cleaned_data["role"], user=request.user
        )
    except ValidationError as exc:
        return _render(request, place, row_errors={username: exc.messages}, status=400)
    return _done(request, place, f"{username} is now {form.cleaned_data['role']}.")


@testbed_page
@require_POST
def member_remove(request, place: Place, username: str):
    _must_manage(place)
    membership = _membership(place, username)
    try:
        services.remove_membership(membership, user=request.user)
    except ValidationError as exc:
        return _render(request, place, row_errors={username: exc.messages}, status=400)
    if membership.user_id == request.user.pk and not request.user.is_staff:
        messages.success(request, f"You left {place.testbed.name}.")
        if request.htmx:
            return HttpResponseClientRedirect(reverse("portal:home"))
        return redirect("portal:home")
    return _done(request, place, f"{username} removed from {place.testbed.name}.")
