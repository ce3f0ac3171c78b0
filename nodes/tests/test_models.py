import pytest
from django.core.exceptions import ValidationError
from django.db import IntegrityError, transaction

from nodes.models import Membership, Node, Testbed


def test_a_testbed_has_the_thesis_defaults(db):
    testbed = Testbed.objects.create(name="Lab", slug="lab")
    assert (testbed.downlink_fport, testbed.region, testbed.rx2_data_rate) == (10, "EU868", 0)


def test_full_clean_stores_a_dev_eui_typed_with_separators_as_16_lowercase_hex(testbed):
    node = Node(testbed=testbed, name="n", dev_eui="70-B3-D5-7E-D0-00-01-02")
    node.full_clean()
    assert node.dev_eui == "70b3d57ed0000102"


def test_it_rejects_a_duplicate_dev_eui_in_any_testbed(testbed, other_testbed):
    Node.objects.create(testbed=testbed, name="a", dev_eui="70b3d57ed0000102")
    duplicate = Node(testbed=other_testbed, name="b", dev_eui="70:B3:D5:7E:D0:00:01:02")
    with pytest.raises(ValidationError) as raised:
        duplicate.full_clean()
    assert "dev_eui" in raised.value.message_dict


def test_a_node_name_is_unique_within_its_testbed_only(testbed, other_testbed):
    Node.objects.create(testbed=testbed, name="n1", dev_eui="0000000000000001")
    Node.objects.create(testbed=other_testbed, name="n1", dev_eui="0000000000000002")
    with pytest.raises(IntegrityError), transaction.atomic():
        Node.objects.create(testbed=testbed, name="n1", dev_eui="0000000000000003")


def test_a_dev_eui_is_saved_and_looked_up_in_canonical_form_even_without_full_clean(testbed):
    Node.objects.create(testbed=testbed, name="raw", dev_eui="70B3-D57E-D000-0102")
    assert Node.objects.get(dev_eui="70:b3:d5:7e:d0:00:01:02").dev_eui == "70b3d57ed0000102"


def test_a_lookup_by_something_that_is_no_eui_finds_nothing(testbed):
    assert not Node.objects.filter(dev_eui="not an eui").exists()


def test_the_database_refuses_a_dev_eui_that_is_no_eui_even_without_full_clean(testbed):
    with pytest.raises(IntegrityError), transaction.atomic():
        Node.objects.create(testbed=testbed, name="raw", dev_eui="xyz")


def test_a_user_has_one_membership_per_testbed(testbed, make_user):
    user = make_user("u", role="viewer", testbed=testbed)
    with pytest.raises(IntegrityError), transaction.atomic():
        Membership.objects.create(user=user, testbed=testbed, role="manager")


def test_the_database_refuses_an_unknown_role(testbed, make_user):
    user = make_user("u")
    with pytest.raises(IntegrityError), transaction.atomic():
        Membership.objects.create(user=user, testbed=testbed, role="owner")


def test_the_database_refuses_an_fport_outside_lorawan_application_ports(db):
    with pytest.raises(IntegrityError), transaction.atomic():
        Testbed.objects.create(name="x", slug="x", downlink_fport=0)
