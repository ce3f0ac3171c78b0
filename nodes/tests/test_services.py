import pytest
from django.core.exceptions import ValidationError

from nodes import services
from nodes.models import Node
from vlp_site.trace.models import TraceEvent


def test_adding_a_node_saves_it_normalised_and_traces_it(testbed, users):
    node = services.add_node(testbed=testbed, user=users["manager"], name="n1", dev_eui="70-B3-D5-7E-D0-00-01-02")
    assert Node.objects.get(pk=node.pk).dev_eui == "70b3d57ed0000102"
    event = TraceEvent.objects.get(kind="node.added")
    assert event.actor == users["manager"] and "70b3d57ed0000102" in event.message


def test_adding_an_invalid_node_saves_nothing_and_traces_nothing(testbed, users):
    with pytest.raises(ValidationError):
        services.add_node(testbed=testbed, user=users["manager"], name="", dev_eui="nope")
    assert not Node.objects.exists() and not TraceEvent.objects.exists()


def test_updating_a_node_traces_only_real_changes(nodes, users):
    services.update_node(nodes[0], user=users["manager"], enabled=True)
    assert not TraceEvent.objects.exists()
    services.update_node(nodes[0], user=users["manager"], enabled=False, description="spare")
    event = TraceEvent.objects.get(kind="node.updated")
    assert event.data["fields"] == ["description", "enabled"]


def test_retiring_a_node_traces_it_as_a_warning(nodes, users):
    services.retire_node(nodes[0], user=users["manager"])
    assert TraceEvent.objects.get(kind="node.retired").level == "warning"


def test_setting_a_membership_twice_with_the_same_role_changes_nothing(testbed, users):
    services.set_membership(testbed=testbed, member=users["outsider"], role="viewer", user=users["manager"])
    services.set_membership(testbed=testbed, member=users["outsider"], role="viewer", user=users["manager"])
    assert TraceEvent.objects.filter(kind="member.changed").count() == 1


def test_it_refuses_an_unknown_role(testbed, users):
    with pytest.raises(ValidationError):
        services.set_membership(testbed=testbed, member=users["outsider"], role="owner", user=users["manager"])
