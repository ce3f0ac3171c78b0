"""The Django admin keeps the inventory: list, search, add through the services, history read-only."""

import datetime as dt
from html.parser import HTMLParser

import pytest

from configs.services import create_configuration
from nodes.models import Node
from vlp_site.trace.models import TraceEvent


@pytest.fixture
def admin_client_(client, users):
    users["staff"].is_superuser = True
    users["staff"].save()
    client.force_login(users["staff"])
    return client


class _ResultRows(HTMLParser):
    """The cells of the admin change list's result table: one list of texts per row
    (a boolean cell reads as its icon's alt text, "True" or "False")."""

    def __init__(self):
        super().__init__()
        self.rows, self._in_table, self._cell = [], False, None

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "table" and attrs.get("id") == "result_list":
            self._in_table = True
        elif self._in_table and tag == "tr":  # header row first, then one per node
            self.rows.append([])
        elif self._in_table and tag in ("td", "th") and self.rows:
            self._cell = []
        elif self._cell is not None and tag == "img":
            self._cell.append(attrs.get("alt", ""))

    def handle_endtag(self, tag):
        if tag == "table":
            self._in_table = False
        elif tag in ("td", "th") and self._cell is not None:
            self.rows[-1].append(" ".join("".join(self._cell).split()))
            self._cell = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)


def result_rows(page: str) -> dict[str, list[str]]:
    """The change list's body rows by their first column's text (the name)."""
    parser = _ResultRows()
    parser.feed(page)
    rows = [row[1:] for row in parser.rows[1:]]  # no header row, no action checkbox cell
    return {row[0]: row[1:] for row in rows}


def test_the_node_list_shows_testbed_dev_eui_enabled_and_last_seen(admin_client_, nodes):
    seen = dt.datetime(2026, 3, 4, 5, 6, tzinfo=dt.UTC)
    Node.objects.filter(pk=nodes[0].pk).update(last_seen_at=seen, battery_mv=3012)
    Node.objects.filter(pk=nodes[1].pk).update(enabled=False)
    rows = result_rows(admin_client_.get("/admin/nodes/node/").content.decode())
    assert rows["node-1"] == ["Lab A", "70b3d57ed0000001", "True", "-", "March 4, 2026, 5:06 a.m.", "3012"]
    assert rows["node-2"] == ["Lab A", "70b3d57ed0000002", "False", "-", "-", "-"]


def test_the_node_list_searches_by_dev_eui(admin_client_, nodes):
    page = admin_client_.get("/admin/nodes/node/?q=ed0000002").content.decode()
    assert "node-2" in page and "node-1" not in page


def test_adding_a_node_in_the_admin_normalises_the_dev_eui_and_traces_it(admin_client_, testbed):
    response = admin_client_.post(
        "/admin/nodes/node/add/",
        {
            "testbed": testbed.pk,
            "name": "from-admin",
            "dev_eui": "70-B3-D5-7E-D0-00-00-42",
            "join_eui": "",
            "description": "",
            "enabled": "on",
            "x": "",
            "y": "",
            "z": "",
            "configurations-TOTAL_FORMS": "0",
            "configurations-INITIAL_FORMS": "0",
        },
    )
    assert response.status_code == 302, response.content.decode()[:2000]
    assert Node.objects.get(name="from-admin").dev_eui == "70b3d57ed0000042"
    assert TraceEvent.objects.filter(kind="node.added", actor__username="staff").exists()


def test_a_nodes_page_shows_its_configuration_history_read_only(admin_client_, testbed, nodes, users):
    create_configuration(
        testbed=testbed, user=users["operator"], modulation="pwm", nodes=nodes[:1], frequency_hz=250, duty_cycle_pct=40
    )
    page = admin_client_.get(f"/admin/nodes/node/{nodes[0].pk}/change/").content.decode()
    assert "configuration history" in page.lower() and "PWM 250 Hz, 40 %" in page
    assert 'name="configurations-0-state"' not in page  # shown, not editable


def test_configurations_are_read_only_in_the_admin(admin_client_, testbed, nodes, users):
    configuration = create_configuration(testbed=testbed, user=users["operator"], modulation="off", nodes=nodes[:1])
    assert admin_client_.get("/admin/configs/configuration/").status_code == 200
    assert admin_client_.get("/admin/configs/configuration/add/").status_code == 403
    page = admin_client_.get(f"/admin/configs/configuration/{configuration.pk}/change/").content.decode()
    assert 'name="_save"' not in page
    assert admin_client_.post(f"/admin/configs/configuration/{configuration.pk}/change/", {}).status_code == 403


def test_a_testbed_page_lists_its_members_inline(admin_client_, testbed, users):
    page = admin_client_.get(f"/admin/nodes/testbed/{testbed.pk}/change/").content.decode()
    assert 'name="memberships-TOTAL_FORMS" value="3"' in page and "operator" in page
