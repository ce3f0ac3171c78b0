"""The MQTT test page: the prefix and the forms by the server, the console's role rules on show."""

import pytest
from django.test import Client
from django.urls import reverse

from nodes.network_servers import NotConfigured


def html_for(user, testbed) -> str:
    client = Client()
    client.force_login(user)
    return client.get(reverse("portal:mqtt", kwargs={"slug": testbed.slug})).content.decode()


def tag(html: str, element_id: str) -> str:
    return html.split(f'id="{element_id}"', 1)[1].split(">", 1)[0]


@pytest.mark.django_db
def test_an_operator_gets_the_prefix_and_working_forms(users, testbed):
    html = html_for(users["operator"], testbed)
    assert '<code id="mqtt-prefix">application/app-a/</code>' in html
    assert "application/app-a/device/{dev_eui}/command/down" in html  # a command topic to start from
    assert 'data-enabled="true"' in html
    for field in ("subscribe-filter", "publish-topic", "publish-payload", "publish-qos"):
        assert "disabled" not in tag(html, field)
    assert all(f'<option value="{qos}">' in html for qos in (0, 1, 2))
    # Every error has its place beside the field.
    for box in ("subscribe-filter-error", "publish-topic-error", "publish-payload-error", "publish-qos-error"):
        assert f'id="{box}"' in html and f'aria-describedby="{box}"' in html
    assert "portal/mqtt.js" in html


@pytest.mark.django_db
def test_retain_is_off_with_the_consoles_reason(users, testbed):
    html = html_for(users["manager"], testbed)
    assert "disabled" in tag(html, "publish-retain")
    assert "queued again by every network server that reconnects" in html


@pytest.mark.django_db
def test_a_viewer_sees_the_console_disabled_with_the_reason(users, testbed):
    html = html_for(users["viewer"], testbed)
    assert 'data-enabled="false"' in html
    reason = "Only operators and managers of Lab A can do this; you are a viewer."
    assert reason in html
    for field in ("subscribe-filter", "publish-topic", "publish-payload", "publish-qos"):
        assert "disabled" in tag(html, field) and reason in tag(html, field)


@pytest.mark.django_db
def test_without_javascript_the_page_says_the_console_needs_it(users, testbed):
    html = html_for(users["operator"], testbed)
    noscript = html.split("<noscript>", 1)[1].split("</noscript>", 1)[0]
    assert "needs JavaScript" in noscript


@pytest.mark.django_db
def test_a_testbed_the_network_server_cannot_place_says_why(users, testbed, monkeypatch):
    def unplaced(testbed):
        raise NotConfigured(f"testbed {testbed.slug} has no network-server application id")

    monkeypatch.setattr("portal.views.mqtt.console_prefix", unplaced)
    html = html_for(users["operator"], testbed)
    assert "The console cannot be used: testbed lab-a has no network-server application id" in html
    assert 'data-enabled="false"' in html
