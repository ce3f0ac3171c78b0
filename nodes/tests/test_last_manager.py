"""A testbed keeps one manager even when two managers step down at the same moment."""

import threading

import pytest
from django.contrib.auth import get_user_model
from django.core.exceptions import ValidationError
from django.db import connection

from nodes import services
from nodes.models import Membership, Testbed

TRIALS = 10


def _race(change, memberships):
    barrier = threading.Barrier(len(memberships))
    outcomes = []

    def step_down(membership):
        try:
            barrier.wait(timeout=10)
            change(membership)
            outcomes.append("done")
        except ValidationError:
            outcomes.append("refused")
        finally:
            connection.close()

    threads = [threading.Thread(target=step_down, args=(m,)) for m in memberships]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(timeout=60)
    return sorted(outcomes)


@pytest.mark.django_db(transaction=True)
@pytest.mark.parametrize("how", ["demote", "remove"])
def test_two_managers_stepping_down_together_leave_one(how):
    if connection.vendor == "sqlite":
        # The test database is SQLite in memory, whose threads fail on a locked table instead of
        # waiting; the file database `make run` uses serialises writers (BEGIN IMMEDIATE).
        pytest.skip("concurrent writers need PostgreSQL (CI runs this on it)")
    users = get_user_model().objects
    for trial in range(TRIALS):
        testbed = Testbed.objects.create(name=f"Race {how} {trial}", slug=f"race-{how}-{trial}")
        managers = [
            Membership.objects.create(testbed=testbed, user=users.create_user(f"m{how}{trial}-{i}"), role="manager")
            for i in range(2)
        ]
        if how == "demote":

            def change(membership, testbed=testbed):
                services.set_membership(testbed=testbed, member=membership.user, role="viewer", user=membership.user)
        else:

            def change(membership):
                services.remove_membership(membership, user=membership.user)

        assert _race(change, managers) == ["done", "refused"], f"trial {trial}"
        assert Membership.objects.filter(testbed=testbed, role="manager").count() == 1
