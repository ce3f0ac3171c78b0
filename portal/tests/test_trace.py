"""The trace page: the first page by the server, the API's filters, load older, and text only."""

import pytest
from django.test import Client
from django.urls import reverse

from portal.views.trace import PAGE_SIZE
from vlp_site.trace.services import Event, emit, emit_many


def browser(user):
    client = Client()
    client.force_login(user)
    return client


def page(user, testbed, **params):
    return browser(user).get(reverse("portal:trace", kwargs={"slug": testbed.slug}), params)


def ids_in(html: str) -> list[int]:
    return [int(part.split('"', 1)[0]) for part in html.split(' data-id="')[1:]]


@pytest.mark.django_db
def test_the_trace_shows_the_testbeds_events_newest_first(users, testbed, other_testbed):
    first = emit(testbed, "node.created", "Node a created.")
    second = emit(testbed, "configuration.created", "Configuration #1 created.", actor=users["operator"])
    emit(other_testbed, "node.created", "Lab B's own node.")
    html = page(users["viewer"], testbed).content.decode()
    assert ids_in(html) == [second.pk, first.pk]
    assert "Lab B&#x27;s own node" not in html and "Lab B's own node" not in html
    assert "operator" in html and "system" in html  # who did it, or the system


@pytest.mark.django_db
def test_filters_by_level_and_kind_prefix_without_javascript(users, testbed):
    info = emit(testbed, "node.created", "a node")
    warning = emit(testbed, "node.malformed", "bad uplink", level="warning")
    config = emit(testbed, "configuration.created", "a configuration")
    assert ids_in(page(users["viewer"], testbed, level="warning").content.decode()) == [warning.pk]
    assert ids_in(page(users["viewer"], testbed, kind="node.").content.decode()) == [warning.pk, info.pk]
    html = page(users["viewer"], testbed, kind="configuration", level="info").content.decode()
    assert ids_in(html) == [config.pk]
    # The filters stay in the form, and trace.js gets them to filter live events the same way.
    assert 'value="configuration"' in html and '<option value="info" selected>' in html
    assert 'data-level="info" data-kind="configuration"' in html


@pytest.mark.django_db
def test_a_bad_level_is_told_beside_its_field_and_keeps_the_kind(users, testbed):
    emit(testbed, "node.created", "a node")
    answer = page(users["viewer"], testbed, level="loud", kind="node.")
    html = answer.content.decode()
    assert answer.status_code == 200 and ids_in(html) == []
    error = html.split('id="trace-level-error">', 1)[1].split("</p>", 1)[0]
    assert "loud" in error and 'value="node."' in html
    assert 'data-live="false"' in html  # no live rows under a filter that is not in force


@pytest.mark.django_db
def test_load_older_pages_back_with_the_filters_and_htmx_gets_rows_only(users, testbed):
    rows = emit_many(testbed, [Event("node.seen", f"event {i}") for i in range(PAGE_SIZE + 5)])
    emit(testbed, "other.kind", "not a node event")
    newest = list(reversed(rows))
    html = page(users["viewer"], testbed, kind="node.").content.decode()
    assert ids_in(html) == [row.pk for row in newest[:PAGE_SIZE]]
    older = f"?kind=node.&amp;before={newest[PAGE_SIZE - 1].pk}"
    assert f'hx-get="{older}"' in html and f'href="{older}"' in html
    url = reverse("portal:trace", kwargs={"slug": testbed.slug})
    fragment = browser(users["viewer"]).get(
        url, {"kind": "node.", "before": newest[PAGE_SIZE - 1].pk}, HTTP_HX_REQUEST="true"
    )
    text = fragment.content.decode()
    assert "<html" not in text and '<div class="trace-page" role="rowgroup">' in text and 'id="trace-older"' in text
    assert ids_in(text) == [row.pk for row in newest[PAGE_SIZE:]]
    assert "No older events match the filters" in text
    # Without JavaScript the same link is a whole page, of older events, not live.
    whole = page(users["viewer"], testbed, kind="node.", before=newest[PAGE_SIZE - 1].pk).content.decode()
    assert "<html" in whole and ids_in(whole) == [row.pk for row in newest[PAGE_SIZE:]]
    assert 'data-live="false"' in whole


@pytest.mark.django_db
def test_an_unknown_before_is_an_error_not_a_500(users, testbed, other_testbed):
    theirs = emit(other_testbed, "node.created", "not yours")
    for value in ("nope", str(theirs.pk), "99999999"):
        answer = page(users["viewer"], testbed, before=value)
        assert answer.status_code == 200 and "There is no event" in answer.content.decode()


@pytest.mark.django_db
def test_event_text_is_shown_as_text(users, testbed):
    emit(testbed, "node.created", '<img src=x onerror="alert(1)">', level="warning")
    html = page(users["viewer"], testbed).content.decode()
    assert "<img src=x" not in html and "&lt;img src=x onerror=" in html


@pytest.mark.django_db
def test_the_page_listens_live_and_says_how_many_rows_it_keeps(users, testbed):
    html = page(users["viewer"], testbed).content.decode()
    assert "portal/trace.js" in html and 'data-live="true"' in html and 'data-max-rows="500"' in html
    assert 'id="trace-pause"' in html and "newest 500 rows" in html


@pytest.mark.django_db
@pytest.mark.parametrize("name", ["trace", "mqtt", "overview"])
def test_no_template_comment_leaks_into_a_page(users, testbed, name):
    html = browser(users["operator"]).get(reverse(f"portal:{name}", kwargs={"slug": testbed.slug})).content.decode()
    assert "{#" not in html and "#}" not in html and "{%" not in html
