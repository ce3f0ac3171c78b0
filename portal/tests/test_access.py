"""Every page of the navigation, for every role: members read it, others get 404, strangers log in."""

import pytest
from django.test import Client
from django.urls import reverse

from portal.navigation import PAGES


def built_pages():
    return [name for name, _ in PAGES]


def browser_for(user) -> Client:
    client = Client()
    if user is not None:
        client.force_login(user)
    return client


@pytest.mark.django_db
@pytest.mark.parametrize("page", built_pages())
@pytest.mark.parametrize("who", ["viewer", "operator", "manager", "staff"])
def test_members_and_staff_see_every_page(users, testbed, nodes, page, who):
    answer = browser_for(users[who]).get(reverse(f"portal:{page}", kwargs={"slug": testbed.slug}))
    assert answer.status_code == 200
    assert testbed.name in answer.content.decode()


@pytest.mark.django_db
@pytest.mark.parametrize("page", built_pages())
def test_a_non_member_gets_404_as_for_a_testbed_that_does_not_exist(users, testbed, page):
    outsider = browser_for(users["outsider"])
    assert outsider.get(reverse(f"portal:{page}", kwargs={"slug": testbed.slug})).status_code == 404
    assert outsider.get(reverse(f"portal:{page}", kwargs={"slug": "no-such-testbed"})).status_code == 404


@pytest.mark.django_db
@pytest.mark.parametrize("page", built_pages())
def test_an_anonymous_visitor_is_sent_to_log_in(testbed, page):
    url = reverse(f"portal:{page}", kwargs={"slug": testbed.slug})
    answer = Client().get(url)
    assert answer.status_code == 302 and answer["Location"].startswith("/accounts/login/?next=")


@pytest.mark.django_db
def test_the_home_page_lists_your_testbeds_with_your_role_and_links_them(users, testbed, other_testbed):
    page = browser_for(users["operator"]).get("/").content.decode()
    assert reverse("portal:overview", kwargs={"slug": testbed.slug}) in page and "operator" in page
    assert other_testbed.name not in page


@pytest.mark.django_db
def test_the_navigation_names_every_page_of_the_testbed(users, testbed):
    page = browser_for(users["viewer"]).get(reverse("portal:overview", kwargs={"slug": testbed.slug}))
    for name in built_pages():
        assert f'href="{reverse(f"portal:{name}", kwargs={"slug": testbed.slug})}"' in page.content.decode()


@pytest.mark.django_db
def test_the_home_page_links_the_api_docs_for_everyone_and_the_admin_for_staff(users):
    assert 'href="/api/docs/"' in Client().get("/").content.decode()
    assert 'href="/admin/"' not in browser_for(users["manager"]).get("/").content.decode()
    assert 'href="/admin/"' in browser_for(users["staff"]).get("/").content.decode()
