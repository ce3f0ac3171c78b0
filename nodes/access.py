"""Who may do what in which testbed.

Roles are per testbed (``Membership``); staff may do everything everywhere.
Every query of testbed-owned objects goes through ``visible_testbeds`` so that
an object of a testbed the user is not a member of is simply not found (404),
never forbidden (403) — its existence is not revealed.
"""

from __future__ import annotations

from django.db.models import F, QuerySet, Value

from nodes.choices import Role
from nodes.models import Membership, Testbed


def visible_testbeds(user) -> QuerySet[Testbed]:
    """Testbeds the user may read."""
    if not getattr(user, "is_authenticated", False):
        return Testbed.objects.none()
    if user.is_staff:
        return Testbed.objects.all()
    return Testbed.objects.filter(memberships__user=user)


def visible_testbeds_with_role(user) -> QuerySet[Testbed]:
    """``visible_testbeds``, each carrying the user's role, read in the same query.

    ``role_in`` (and so ``has_role``) then answers for that user without a query of
    its own: one round trip less for every write that looks up a testbed and checks
    the role.
    """
    testbeds = visible_testbeds(user)
    if not getattr(user, "is_authenticated", False):
        return testbeds
    # A member's role comes from the membership row the visibility filter joins already
    # (one per user and testbed): no subquery, which cost more to compile than to run.
    role = Value(Role.MANAGER) if user.is_staff else F("memberships__role")
    return testbeds.annotate(role_user_id=Value(user.pk), user_role=role)


def visible_testbed_with_role(user, slug: str) -> Testbed | None:
    """``visible_testbeds_with_role(user).get(slug=slug)``, or None where that finds
    nothing: one query, and ``role_in`` then needs none."""
    return visible_testbeds_with_role(user).filter(slug=slug).first()


def testbeds_with_role(user, role: str) -> QuerySet[Testbed]:
    """Testbeds in which the user holds ``role`` or a higher one."""
    if not getattr(user, "is_authenticated", False):
        return Testbed.objects.none()
    if user.is_staff:
        return Testbed.objects.all()
    allowed = [r for r in Role.values if Role.rank(r) >= Role.rank(role)]
    return Testbed.objects.filter(memberships__user=user, memberships__role__in=allowed)


def role_in(user, testbed: Testbed | int) -> str | None:
    """The user's role in the testbed (staff count as managers), or None."""
    if not getattr(user, "is_authenticated", False):
        return None
    if user.is_staff:
        return Role.MANAGER
    # Read with the testbed for this very user (``visible_testbeds_with_role``).
    if getattr(testbed, "role_user_id", None) == user.pk:
        return testbed.user_role
    testbed_id = testbed if isinstance(testbed, int) else testbed.pk
    return _membership_role(user, testbed_id).first()


def _membership_role(user, testbed_id):
    return Membership.objects.filter(user=user, testbed_id=testbed_id).values_list("role", flat=True)[:1]


def has_role(user, testbed: Testbed | int, role: str) -> bool:
    """Whether the user holds ``role`` (or a higher one) in the testbed."""
    held = role_in(user, testbed)
    return held is not None and Role.rank(held) >= Role.rank(role)
