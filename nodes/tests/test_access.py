"""Roles read together with the testbed (``visible_testbeds_with_role``)."""

import pytest
from django.db import connection
from django.test.utils import CaptureQueriesContext

from nodes.access import has_role, role_in, visible_testbed_with_role, visible_testbeds_with_role
from nodes.choices import Role
from nodes.models import Membership


@pytest.mark.parametrize(
    ("who", "role"),
    [("viewer", Role.VIEWER), ("operator", Role.OPERATOR), ("manager", Role.MANAGER), ("staff", Role.MANAGER)],
)
def test_a_testbed_read_with_the_role_answers_role_checks_without_a_query(testbed, users, who, role):
    user = users[who]
    found = visible_testbeds_with_role(user).get(slug=testbed.slug)
    with CaptureQueriesContext(connection) as queries:
        assert role_in(user, found) == role
        assert has_role(user, found, Role.OPERATOR) == (Role.rank(role) >= Role.rank(Role.OPERATOR))
    assert queries.captured_queries == []


def test_a_testbed_read_for_someone_else_is_checked_for_the_asking_user(testbed, users):
    # The role read with the testbed belongs to the user it was read for, never to another.
    read_by_manager = visible_testbeds_with_role(users["manager"]).get(slug=testbed.slug)
    assert role_in(users["viewer"], read_by_manager) == Role.VIEWER
    assert not has_role(users["outsider"], read_by_manager, Role.VIEWER)


def test_testbeds_the_user_is_not_a_member_of_stay_invisible(testbed, other_testbed, users):
    assert list(visible_testbeds_with_role(users["operator"])) == [testbed]
    assert not visible_testbeds_with_role(users["anonymous"]).exists()


@pytest.mark.parametrize("who", ["viewer", "operator", "manager", "outsider", "staff", "anonymous"])
def test_the_one_testbed_lookup_answers_what_the_queryset_answers(testbed, other_testbed, users, who):
    user = users[who]
    if who == "outsider":  # a member of the other testbed only
        Membership.objects.create(user=user, testbed=other_testbed, role=Role.OPERATOR)
    for slug in (testbed.slug, other_testbed.slug, "no-such-testbed"):
        expected = visible_testbeds_with_role(user).filter(slug=slug).first()
        with CaptureQueriesContext(connection) as queries:
            found = visible_testbed_with_role(user, slug)
        assert len(queries) <= 1
        assert found == expected, (who, slug)
        if found is not None:
            assert (found.role_user_id, found.user_role) == (expected.role_user_id, expected.user_role)
            assert role_in(user, found) == role_in(user, expected)
