"""Which testbed a portal page is about, and what the user may do there.

A page of a testbed the user cannot see answers 404 (as the API does: its existence
is not revealed). The role decides which controls are enabled; a disabled control
carries the reason (``Place.reason``) so a viewer learns why, not just that.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

from django.contrib.auth.decorators import login_required
from django.http import Http404

from nodes.access import role_in, visible_testbed_with_role
from nodes.choices import Role
from nodes.models import Testbed


@dataclass(frozen=True)
class Place:
    """A testbed and the user's role in it (staff count as managers)."""

    testbed: Testbed
    role: str

    def holds(self, role: str) -> bool:
        return Role.rank(self.role) >= Role.rank(role)

    @property
    def can_operate(self) -> bool:
        return self.holds(Role.OPERATOR)

    @property
    def can_manage(self) -> bool:
        return self.holds(Role.MANAGER)

    def reason(self, role: str) -> str:
        """Why a control needing ``role`` is disabled ('' when it is not)."""
        if self.holds(role):
            return ""
        needed = "operators and managers" if role == Role.OPERATOR else "managers"
        article = "an" if self.role[:1] in "aeiou" else "a"
        return f"Only {needed} of {self.testbed.name} can do this; you are {article} {self.role}."

    # For templates, which cannot pass an argument: the reason beside a disabled control.
    @property
    def operate_reason(self) -> str:
        return self.reason(Role.OPERATOR)

    @property
    def manage_reason(self) -> str:
        return self.reason(Role.MANAGER)


def place_or_404(user, slug: str) -> Place:
    testbed = visible_testbed_with_role(user, slug)
    if testbed is None:
        raise Http404("No such testbed.")
    return Place(testbed, role_in(user, testbed))


def testbed_page(view):
    """A view of one testbed: login required, ``place`` passed after the request, 404 for non-members."""

    @login_required
    @functools.wraps(view)
    def wrapper(request, slug: str, *args, **kwargs):
        return view(request, place_or_404(request.user, slug), *args, **kwargs)

    return wrapper
