"""The members page: everyone sees the members; managers add, change and remove them; a testbed keeps a manager."""

import pytest
from django.test import Client
from django.urls import reverse

from nodes.models import Membership
from vlp_site.trace.models import TraceEvent

LAST_MANAGER = "A testbed keeps at least one manager."


def browser(user) -> Client:
    client = Client()
    client.force_login(user)
    return client


def url(name, testbed, **kwargs):
    return reverse(f"portal:{name}", kwargs={"slug": testbed.slug, **kwargs})


def role_of(testbed, username):
    return Membership.objects.filter(testbed=testbed, user__username=username).values_list("role", flat=True).first()


def member_item(page: str, username: str) -> str:
    return page.split(f'data-username="{username}"', 1)[1].split('<li class="member"', 1)[0]


@pytest.mark.django_db
def test_every_member_sees_the_members_and_their_roles(users, testbed):
    page = browser(users["viewer"]).get(url("members", testbed)).content.decode()
    for who in ("viewer", "operator", "manager"):
        assert f'<span class="role role-{who}">{who}</span>' in member_item(page, who)
    assert "outsider" not in page and "3 members" in page


@pytest.mark.django_db
@pytest.mark.parametrize("who", ["viewer", "operator"])
def test_who_is_not_a_manager_sees_the_controls_disabled_with_the_reason(users, testbed, who):
    reason = f"Only managers of Lab A can do this; you are {'an' if who == 'operator' else 'a'} {who}."
    page = browser(users[who]).get(url("members", testbed)).content.decode()
    assert page.count(f'<fieldset class="plain" disabled title="{reason}">') == 3 * 2 + 1
    assert f'title="{reason}">Add the member</button>' in page


@pytest.mark.django_db
def test_a_manager_adds_a_member(users, testbed, make_user):
    make_user("newcomer")
    client = browser(users["manager"])
    answer = client.post(url("member-add", testbed), {"username": "newcomer", "role": "operator"})
    assert answer.status_code == 302 and answer["Location"] == url("members", testbed)
    assert role_of(testbed, "newcomer") == "operator"
    assert TraceEvent.objects.filter(kind="member.changed", data__user="newcomer").exists()
    assert "newcomer joined as operator." in client.get(url("members", testbed)).content.decode()


@pytest.mark.django_db
@pytest.mark.parametrize(
    "username, role, field, message",
    [
        ("nobody", "viewer", "username", "Object with username=nobody does not exist."),
        ("operator", "viewer", "username", "operator is already a member; change their role instead."),
        ("outsider", "boss", "role", "Select a valid choice. boss is not one of the available choices."),
        ("", "viewer", "username", "This field is required."),
    ],
)
def test_adding_a_member_is_refused_beside_the_field(users, testbed, username, role, field, message):
    answer = browser(users["manager"]).post(url("member-add", testbed), {"username": username, "role": role})
    page = answer.content.decode()
    assert answer.status_code == 400
    group = page.split(f'<label for="id_{field}">', 1)[1].split('<div class="field">', 1)[0]
    assert message in group
    assert role_of(testbed, "operator") == "operator" and role_of(testbed, "outsider") is None


@pytest.mark.django_db
def test_an_inactive_user_cannot_be_added(users, testbed, make_user):
    idle = make_user("idle")
    idle.is_active = False
    idle.save()
    answer = browser(users["manager"]).post(url("member-add", testbed), {"username": "idle", "role": "viewer"})
    assert answer.status_code == 400 and role_of(testbed, "idle") is None


@pytest.mark.django_db
def test_a_manager_changes_a_role(users, testbed):
    answer = browser(users["manager"]).post(url("member-role", testbed, username="viewer"), {"role": "operator"})
    assert answer.status_code == 302 and role_of(testbed, "viewer") == "operator"


@pytest.mark.django_db
def test_the_last_manager_keeps_the_role_and_is_told_why_beside_it(users, testbed):
    answer = browser(users["manager"]).post(url("member-role", testbed, username="manager"), {"role": "viewer"})
    assert answer.status_code == 400 and LAST_MANAGER in member_item(answer.content.decode(), "manager")
    assert role_of(testbed, "manager") == "manager"
    answer = browser(users["manager"]).post(url("member-remove", testbed, username="manager"))
    assert answer.status_code == 400 and LAST_MANAGER in member_item(answer.content.decode(), "manager")
    assert role_of(testbed, "manager") == "manager"


@pytest.mark.django_db
def test_a_manager_removes_a_member(users, testbed):
    answer = browser(users["manager"]).post(url("member-remove", testbed, username="operator"))
    assert answer.status_code == 302 and role_of(testbed, "operator") is None
    assert TraceEvent.objects.filter(kind="member.removed").exists()


@pytest.mark.django_db
def test_a_manager_who_leaves_goes_home(users, testbed, make_user):
    second = make_user("second", role="manager", testbed=testbed)
    answer = browser(second).post(url("member-remove", testbed, username="second"))
    assert answer.status_code == 302 and answer["Location"] == reverse("portal:home")


@pytest.mark.django_db
@pytest.mark.parametrize(
    "action, data",
    [
        ("member-add", {"username": "outsider", "role": "viewer"}),
        ("member-role", {"role": "manager"}),
        ("member-remove", {}),
    ],
)
@pytest.mark.parametrize("who", ["viewer", "operator"])
def test_only_managers_change_members(users, testbed, action, data, who):
    target = {} if action == "member-add" else {"username": "viewer"}
    answer = browser(users[who]).post(url(action, testbed, **target), data)
    assert answer.status_code == 403
    assert role_of(testbed, "viewer") == "viewer" and role_of(testbed, "outsider") is None


@pytest.mark.django_db
def test_a_member_of_another_testbed_is_not_found_here(users, testbed, other_testbed, make_user):
    make_user("elsewhere", role="viewer", testbed=other_testbed)
    answer = browser(users["manager"]).post(url("member-remove", testbed, username="elsewhere"))
    assert answer.status_code == 404 and role_of(other_testbed, "elsewhere") == "viewer"


@pytest.mark.django_db
def test_changes_are_posts(users, testbed):
    assert browser(users["manager"]).get(url("member-remove", testbed, username="viewer")).status_code == 405
    assert role_of(testbed, "viewer") == "viewer"


@pytest.mark.django_db
def test_htmx_gets_the_members_section_back_also_with_a_refusal(users, testbed):
    client = browser(users["manager"])
    done = client.post(url("member-role", testbed, username="viewer"), {"role": "operator"}, HTTP_HX_REQUEST="true")
    text = done.content.decode()
    assert done.status_code == 200 and text.startswith('<div id="members"') and "viewer is now operator." in text
    refused = client.post(url("member-role", testbed, username="manager"), {"role": "viewer"}, HTTP_HX_REQUEST="true")
    assert refused.status_code == 200 and LAST_MANAGER in member_item(refused.content.decode(), "manager")


@pytest.mark.django_db
def test_the_members_page_takes_a_fixed_number_of_queries(users, testbed, make_user, django_assert_max_num_queries):
    for i in range(60):
        make_user(f"member{i:02}", role="viewer", testbed=testbed)
    client = browser(users["manager"])
    with django_assert_max_num_queries(5 + 2):  # +2: the header's status lights (last uplink, robot)
        page = client.get(url("members", testbed)).content.decode()
    assert "63 members" in page
