"""The node inventory pages: list, search and filters, add and create, retire and purge, a node's page."""

import datetime as dt
import json

import pytest
from django.test import Client
from django.urls import reverse
from django.utils import timezone

from configs.models import Configuration, NodeConfiguration
from configs.services import create_configuration
from nodes import services
from nodes.models import Node
from nodes.tests.test_lifecycle import RecordingNetworkServer
from vlp_site.trace.models import TraceEvent

APP_KEY = "2B7E1516-28AED2A6-ABF71588-09CF4F3C"
NEW_EUI = "70b3d57ed00000aa"


@pytest.fixture
def ns(monkeypatch):
    recording = RecordingNetworkServer()
    monkeypatch.setattr(services, "get_network_server", lambda: recording)
    return recording


def browser(user) -> Client:
    client = Client()
    client.force_login(user)
    return client


def url(name, testbed, **kwargs):
    return reverse(f"portal:{name}", kwargs={"slug": testbed.slug, **kwargs})


def listed(page: str) -> list[str]:
    """The DevEUIs of the list's rows, in order."""
    import re

    return re.findall(r'<tr class="node-row[^"]*" data-base-class="node-row" data-dev-eui="([0-9a-f]{16})"', page)


def new_node(**changes):
    data = {"mode": "add", "name": "new", "dev_eui": "70-B3-D5-7E-D0-00-00-AA", "x": "1.5", "y": "2", "enabled": "on"}
    data.update(changes)
    return data


# --- the list


@pytest.mark.django_db
def test_the_list_shows_the_nodes_in_service_with_their_state(users, testbed, nodes):
    create_configuration(
        testbed=testbed, user=users["operator"], modulation="pwm", nodes=[nodes[0]], frequency_hz=200, duty_cycle_pct=50
    )
    Node.objects.filter(pk=nodes[2].pk).update(retired_at=timezone.now())
    page = browser(users["viewer"]).get(url("nodes", testbed)).content.decode()
    assert listed(page) == [nodes[0].dev_eui, nodes[1].dev_eui]
    assert "PWM 200 Hz, 50 % (queued)" in page and "never configured" in page and "never seen" in page


@pytest.mark.django_db
@pytest.mark.parametrize(
    "status, expected", [("retired", [2]), ("all", [0, 1, 2]), ("in-service", [0, 1]), ("bogus", [0, 1])]
)
def test_retired_nodes_are_listed_with_a_filter(users, testbed, nodes, status, expected):
    Node.objects.filter(pk=nodes[2].pk).update(retired_at=timezone.now(), enabled=False)
    page = browser(users["viewer"]).get(url("nodes", testbed), {"status": status}).content.decode()
    assert listed(page) == [nodes[i].dev_eui for i in expected]
    if status == "retired":
        assert "retired " + timezone.now().strftime("%Y-%m-%d") in page


@pytest.mark.django_db
def test_the_enabled_filter(users, testbed, nodes):
    Node.objects.filter(pk=nodes[1].pk).update(enabled=False)
    client = browser(users["viewer"])
    assert listed(client.get(url("nodes", testbed), {"enabled": "false"}).content.decode()) == [nodes[1].dev_eui]
    assert nodes[1].dev_eui not in listed(client.get(url("nodes", testbed), {"enabled": "true"}).content.decode())


@pytest.mark.django_db
@pytest.mark.parametrize(
    "typed",
    ["70-B3-D5-7E-D0-00-00-02", "70:B3:D5:7E:D0:00:00:02", "70B3 D57E D000 0002", "0x70B3D57ED0000002", "node-2"],
)
def test_a_dev_eui_is_found_in_any_spelling(users, testbed, nodes, typed):
    page = browser(users["viewer"]).get(url("nodes", testbed), {"q": typed}).content.decode()
    assert listed(page) == [nodes[1].dev_eui]


@pytest.mark.django_db
def test_part_of_a_dev_eui_or_a_name_finds_every_match(users, testbed, nodes):
    client = browser(users["viewer"])
    assert len(listed(client.get(url("nodes", testbed), {"q": "D0-00-00"}).content.decode())) == 3
    page = client.get(url("nodes", testbed), {"q": "no-such-thing"}).content.decode()
    assert listed(page) == [] and "No node matches." in page


@pytest.mark.django_db
def test_the_list_is_paginated(users, testbed):
    Node.objects.bulk_create(Node(testbed=testbed, name=f"n{i:03}", dev_eui=f"70b3d57e{i:08x}") for i in range(105))
    client = browser(users["viewer"])
    first = client.get(url("nodes", testbed), {"q": "n"}).content.decode()
    assert len(listed(first)) == 100 and "105 nodes found" in first and "Page 1 of 2" in first
    assert 'href="?q=n&amp;page=2"' in first
    second = client.get(url("nodes", testbed), {"q": "n", "page": "2"}).content.decode()
    assert len(listed(second)) == 5


@pytest.mark.django_db
def test_an_htmx_request_gets_the_list_alone(users, testbed, nodes):
    page = browser(users["viewer"]).get(url("nodes", testbed), {"q": "node-1"}, HTTP_HX_REQUEST="true")
    text = page.content.decode()
    assert text.lstrip().startswith('<section class="card" id="node-list"') and "<html" not in text
    assert listed(text) == [nodes[0].dev_eui] and "?q=node-1" in text  # its refresh keeps the search


@pytest.mark.django_db
def test_a_viewer_sees_the_controls_disabled_with_the_reason(users, testbed, nodes):
    reason = "Only managers of Lab A can do this; you are a viewer."
    client = browser(users["viewer"])
    page = client.get(url("nodes", testbed)).content.decode()
    assert f'disabled title="{reason}">Retire…</button>' in page
    assert f'disabled title="{reason}">Add a node…</button>' in page
    assert url("node-create", testbed) not in page
    add = client.get(url("node-create", testbed)).content.decode()
    assert f'<fieldset class="plain" disabled title="{reason}">' in add
    confirm = client.get(url("node-retire", testbed, dev_eui=nodes[0].dev_eui)).content.decode()
    assert f'disabled title="{reason}"' in confirm


@pytest.mark.django_db
def test_a_manager_has_the_controls(users, testbed, nodes):
    page = browser(users["manager"]).get(url("nodes", testbed)).content.decode()
    assert f'href="{url("node-retire", testbed, dev_eui=nodes[0].dev_eui)}"' in page
    assert f'href="{url("node-create", testbed)}"' in page and "disabled" not in page


# --- adding and creating


@pytest.mark.django_db
def test_a_manager_adds_a_node_to_the_inventory_only(users, testbed, ns):
    answer = browser(users["manager"]).post(url("node-create", testbed), new_node())
    node = Node.objects.get(dev_eui=NEW_EUI)
    assert answer.status_code == 302 and answer["Location"] == url("node", testbed, dev_eui=NEW_EUI)
    assert (node.testbed, node.name, node.x, node.y, node.enabled, node.created_by) == (
        testbed,
        "new",
        1.5,
        2.0,
        True,
        users["manager"],
    )
    assert ns.calls == []
    assert TraceEvent.objects.filter(kind="node.added").count() == 1


@pytest.mark.django_db
def test_a_manager_creates_a_node_in_the_network_server_and_the_key_is_never_shown_or_kept(users, testbed, ns):
    client = browser(users["manager"])
    answer = client.post(url("node-create", testbed), new_node(mode="create", app_key=APP_KEY), follow=True)
    assert answer.status_code == 200 and "created in the network server and added" in answer.content.decode()
    assert ns.devices[NEW_EUI][1] == "2b7e151628aed2a6abf7158809cf4f3c"
    assert Node.objects.filter(dev_eui=NEW_EUI).exists()
    stored = json.dumps(list(Node.objects.values()) + list(TraceEvent.objects.values("message", "data")), default=str)
    key = "2b7e151628aed2a6abf7158809cf4f3c"
    assert key not in stored.lower() and key not in answer.content.decode().lower().replace("-", "")


@pytest.mark.django_db
def test_a_bad_dev_eui_is_refused_beside_its_field_and_nothing_else_is_lost_but_the_key(users, testbed, ns):
    answer = browser(users["manager"]).post(
        url("node-create", testbed), new_node(mode="create", dev_eui="70-B3-XX", app_key=APP_KEY, description="ceiling")
    )
    page = answer.content.decode()
    assert answer.status_code == 400
    field = page.split('class="field field-dev_eui"', 1)[1].split('class="field field-', 1)[0]
    assert "70-B3-XX is not an EUI-64: expected 16 hex digits" in field
    assert (
        'value="new"' in page
        and "ceiling</textarea>" in page
        and 'value="create" required id="id_mode_0" checked' in page
    )
    assert "2B7E1516" not in page and ns.calls == [] and not Node.objects.exists()


@pytest.mark.django_db
@pytest.mark.parametrize(
    "mode, key, message",
    [
        ("create", "", "Creating the device in the network server needs its AppKey."),
        ("add", APP_KEY, "An AppKey is only used when creating the device in the network server."),
        ("create", "00112233", "An AppKey is 32 hex digits (16 bytes); separators and case do not matter."),
    ],
)
def test_the_app_key_rules_are_told_beside_the_key(users, testbed, ns, mode, key, message):
    answer = browser(users["manager"]).post(url("node-create", testbed), new_node(mode=mode, app_key=key))
    field = answer.content.decode().split('class="field field-app_key"', 1)[1].split('class="field field-', 1)[0]
    assert answer.status_code == 400 and message in field
    assert not Node.objects.exists() and ns.calls == []


@pytest.mark.django_db
def test_a_taken_dev_eui_names_its_holder_to_who_may_see_it(users, testbed, other_testbed, nodes, ns):
    client = browser(users["manager"])
    page = client.post(url("node-create", testbed), new_node(dev_eui=nodes[0].dev_eui.upper())).content.decode()
    assert "The node node-1 of Lab A has this DevEUI already." in page
    Node.objects.create(testbed=other_testbed, name="theirs", dev_eui="70b3d57ed00000bb")
    page = client.post(url("node-create", testbed), new_node(dev_eui="70b3d57ed00000bb")).content.decode()
    assert services.DEV_EUI_UNAVAILABLE in page and "theirs" not in page and "Lab B" not in page


@pytest.mark.django_db
def test_a_refusal_of_the_network_server_is_told_beside_the_choice_to_create(users, testbed, ns):
    ns.refuse = "ChirpStack refused the device: object already exists"
    answer = browser(users["manager"]).post(url("node-create", testbed), new_node(mode="create", app_key=APP_KEY))
    field = answer.content.decode().split('class="field field-mode"', 1)[1].split('class="field field-', 1)[0]
    assert answer.status_code == 400 and "object already exists" in field and not Node.objects.exists()
    ns.refuse, ns.away = None, True
    answer = browser(users["manager"]).post(url("node-create", testbed), new_node(mode="create", app_key=APP_KEY))
    field = answer.content.decode().split('class="field field-mode"', 1)[1].split('class="field field-', 1)[0]
    assert "did not answer" in field and "Nothing was changed." in field and not Node.objects.exists()


@pytest.mark.django_db
def test_a_bad_coordinate_is_refused_beside_it(users, testbed, ns):
    answer = browser(users["manager"]).post(url("node-create", testbed), new_node(x="1e9"))
    field = answer.content.decode().split('class="field field-x"', 1)[1].split('class="field field-', 1)[0]
    assert answer.status_code == 400 and "less than or equal to 10000" in field


@pytest.mark.django_db
@pytest.mark.parametrize("who", ["viewer", "operator"])
def test_only_managers_add_nodes(users, testbed, ns, who):
    assert browser(users[who]).post(url("node-create", testbed), new_node()).status_code == 403
    assert not Node.objects.exists()


@pytest.mark.django_db
def test_a_change_needs_the_csrf_token(users, testbed, ns):
    client = Client(enforce_csrf_checks=True)
    client.force_login(users["manager"])
    assert client.post(url("node-create", testbed), new_node()).status_code == 403
    assert not Node.objects.exists()


# --- retiring and purging


@pytest.mark.django_db
def test_retiring_by_dev_eui_goes_to_its_confirmation(users, testbed, nodes):
    answer = browser(users["manager"]).get(url("node-retire-lookup", testbed), {"dev_eui": "70-B3-D5-7E-D0-00-00-02"})
    assert answer.status_code == 302 and answer["Location"] == url("node-retire", testbed, dev_eui=nodes[1].dev_eui)
    assert Node.objects.get(pk=nodes[1].pk).retired_at is None  # nothing happens before the confirmation


@pytest.mark.django_db
@pytest.mark.parametrize(
    "typed, message",
    [
        ("70-B3", "70-B3 is not an EUI-64"),
        ("70b3d57ed00000ff", "No node 70b3d57ed00000ff in Lab A."),
        ("70b3d57ed0000003", "node-3 (70b3d57ed0000003) is retired already."),
    ],
)
def test_retiring_a_dev_eui_that_is_not_a_node_in_service_says_why_beside_it(users, testbed, nodes, typed, message):
    Node.objects.filter(pk=nodes[2].pk).update(retired_at=timezone.now())
    answer = browser(users["manager"]).get(url("node-retire-lookup", testbed), {"dev_eui": typed})
    form = answer.content.decode().split('id="retire-node"', 1)[1]
    assert answer.status_code == 400 and message in form and f'value="{typed}"' in form


@pytest.mark.django_db
def test_a_manager_retires_a_node_after_confirming_and_its_history_stays(users, testbed, nodes, ns):
    ns.devices[nodes[0].dev_eui] = (None, None)
    create_configuration(
        testbed=testbed, user=users["operator"], modulation="pwm", nodes=[nodes[0]], frequency_hz=200, duty_cycle_pct=50
    )
    client = browser(users["manager"])
    confirm = client.get(url("node-retire", testbed, dev_eui=nodes[0].dev_eui)).content.decode()
    assert "Retire node-1" in confirm and "Its history is kept" in confirm
    answer = client.post(url("node-retire", testbed, dev_eui=nodes[0].dev_eui), follow=True)
    node = Node.objects.get(pk=nodes[0].pk)
    assert node.retired_at is not None and ("delete", nodes[0].dev_eui) in ns.calls
    assert NodeConfiguration.objects.filter(node=node, state="failed").count() == 1
    assert "node-1 (70b3d57ed0000001) retired; its history is kept." in answer.content.decode()
    assert nodes[0].dev_eui not in listed(answer.content.decode())


@pytest.mark.django_db
def test_a_network_server_that_cannot_be_reached_leaves_the_node_in_service(users, testbed, nodes, ns):
    ns.away = True
    answer = browser(users["manager"]).post(url("node-retire", testbed, dev_eui=nodes[0].dev_eui))
    assert answer.status_code == 400 and "did not answer" in answer.content.decode()
    assert Node.objects.get(pk=nodes[0].pk).retired_at is None


@pytest.mark.django_db
@pytest.mark.parametrize("action", ["node-retire", "node-purge"])
@pytest.mark.parametrize("who", ["viewer", "operator"])
def test_only_managers_retire_or_purge(users, testbed, nodes, ns, action, who):
    answer = browser(users[who]).post(url(action, testbed, dev_eui=nodes[0].dev_eui), {"understood": "on"})
    assert answer.status_code == 403
    assert Node.objects.filter(pk=nodes[0].pk, retired_at__isnull=True).exists()


@pytest.mark.django_db
def test_purging_needs_the_box_ticked_then_erases_the_node_and_its_history(users, testbed, nodes, ns):
    create_configuration(
        testbed=testbed, user=users["operator"], modulation="pwm", nodes=[nodes[0]], frequency_hz=200, duty_cycle_pct=50
    )
    services.retire_node(nodes[0], user=users["manager"])
    client = browser(users["manager"])
    page = client.get(url("node-purge", testbed, dev_eui=nodes[0].dev_eui)).content.decode()
    assert "configuration history (1 row)" in page
    refused = client.post(url("node-purge", testbed, dev_eui=nodes[0].dev_eui))
    assert refused.status_code == 400 and "Tick this to purge; retiring keeps the history." in refused.content.decode()
    assert Node.objects.filter(pk=nodes[0].pk).exists()
    done = client.post(url("node-purge", testbed, dev_eui=nodes[0].dev_eui), {"understood": "on"})
    assert done.status_code == 302 and not Node.objects.filter(pk=nodes[0].pk).exists()
    assert not NodeConfiguration.objects.filter(node_id=nodes[0].pk).exists()


# --- a node's page


@pytest.mark.django_db
def test_the_node_page_shows_its_history_and_alive_telemetry(users, testbed, nodes):
    first = create_configuration(
        testbed=testbed, user=users["operator"], modulation="pwm", nodes=[nodes[0]], frequency_hz=200, duty_cycle_pct=50
    )
    NodeConfiguration.objects.filter(pk=first.saved_rows[0].pk).update(
        state="applied", applied_at=timezone.now(), achieved_frequency_mhz=199_950
    )
    second = create_configuration(
        testbed=testbed, user=users["operator"], modulation="pwm", nodes=[nodes[0]], frequency_hz=300, duty_cycle_pct=50
    )
    NodeConfiguration.objects.filter(pk=second.saved_rows[0].pk).update(
        state="failed", failed_at=timezone.now(), reason="no report from node"
    )
    Node.objects.filter(pk=nodes[0].pk).update(
        last_seen_at=timezone.now() - dt.timedelta(minutes=3), battery_mv=3301, temperature_c=24.56
    )
    page = browser(users["viewer"]).get(url("node", testbed, dev_eui=nodes[0].dev_eui)).content.decode()
    assert "2 configurations of this node, newest first." in page
    assert page.index("PWM 300 Hz") < page.index("PWM 200 Hz, 50 %</td>")  # newest first
    assert "no report from node" in page and "generates 199.95 Hz" in page
    assert "seen 3 minutes ago" in page and "battery 3301 mV" in page and "24.6 °C" in page
    current = page.split('data-field="current">', 1)[1].split("<", 1)[0]
    assert current == "PWM 200 Hz, 50 %"


@pytest.mark.django_db
def test_the_node_page_answers_to_any_spelling_by_redirecting(users, testbed, nodes):
    client = browser(users["viewer"])
    answer = client.get(url("node", testbed, dev_eui="70-B3-D5-7E-D0-00-00-01"))
    assert answer.status_code == 302 and answer["Location"] == url("node", testbed, dev_eui=nodes[0].dev_eui)
    assert client.get(url("node", testbed, dev_eui="not-an-eui")).status_code == 404
    assert client.get(url("node", testbed, dev_eui="70b3d57ed00000ff")).status_code == 404


@pytest.mark.django_db
def test_a_node_of_another_testbed_is_not_found_here(users, testbed, other_testbed):
    theirs = Node.objects.create(testbed=other_testbed, name="theirs", dev_eui="70b3d57ed00000bb")
    client = browser(users["manager"])
    assert client.get(url("node", testbed, dev_eui=theirs.dev_eui)).status_code == 404
    assert client.post(url("node-retire", testbed, dev_eui=theirs.dev_eui)).status_code == 404
    assert Node.objects.get(pk=theirs.pk).retired_at is None


@pytest.mark.django_db
def test_a_retired_node_keeps_its_page(users, testbed, nodes, ns):
    services.retire_node(nodes[0], user=users["manager"])
    page = browser(users["viewer"]).get(url("node", testbed, dev_eui=nodes[0].dev_eui)).content.decode()
    assert "retired</span> on" in page


@pytest.mark.django_db
def test_an_htmx_request_gets_the_live_part_of_the_node_page(users, testbed, nodes):
    answer = browser(users["viewer"]).get(url("node", testbed, dev_eui=nodes[0].dev_eui), HTTP_HX_REQUEST="true")
    assert answer.content.decode().startswith('<div id="node-live"')


# --- states for live pages


@pytest.mark.django_db
def test_states_are_answered_for_the_named_nodes_of_this_testbed_only(users, testbed, other_testbed, nodes):
    theirs = Node.objects.create(testbed=other_testbed, name="theirs", dev_eui="70b3d57ed00000bb")
    create_configuration(
        testbed=testbed, user=users["operator"], modulation="pwm", nodes=[nodes[0]], frequency_hz=200, duty_cycle_pct=50
    )
    answer = browser(users["viewer"]).get(
        url("node-states", testbed), {"dev_eui": ["70-B3-D5-7E-D0-00-00-01", theirs.dev_eui, "junk"]}
    )
    states = answer.json()["states"]
    assert list(states) == [nodes[0].dev_eui]
    assert states[nodes[0].dev_eui]["pending"] == "PWM 200 Hz, 50 % (queued)"
    assert "pending pending-queued" in states[nodes[0].dev_eui]["classes"]


# --- query counts


@pytest.fixture
def big_testbed(testbed, users):
    """1 000 nodes and 10 000 node configurations (ten of each node, the newest applied)."""
    many = Node.objects.bulk_create(
        Node(testbed=testbed, name=f"n{i:04}", dev_eui=f"70b3d57e{i:08x}", x=i % 40 * 0.5, y=i // 40 * 0.5)
        for i in range(1000)
    )
    for round_ in range(10):
        configuration = Configuration.objects.create(
            testbed=testbed, modulation="pwm", frequency_hz=100, duty_cycle_pct=50
        )
        NodeConfiguration.objects.bulk_create(
            NodeConfiguration(
                configuration=configuration,
                node=node,
                position=i,
                modulation="pwm",
                frequency_hz=100 + i,
                duty_cycle_pct=50,
                payload=b"\x01",
                state="applied" if round_ == 9 else "failed",
                reason="" if round_ == 9 else "superseded",
            )
            for i, node in enumerate(many)
        )
    return many


@pytest.mark.django_db
def test_the_pages_of_a_big_testbed_take_a_fixed_number_of_queries(
    users, testbed, big_testbed, django_assert_max_num_queries
):
    client = browser(users["manager"])
    # Each page's own queries, +2 for the header's status lights (the nodes' last uplink, the robot).
    with django_assert_max_num_queries(8 + 2):
        page = client.get(url("nodes", testbed)).content.decode()
    assert len(listed(page)) == 100 and "PWM 100 Hz, 50 %" in page
    with django_assert_max_num_queries(8 + 2):
        page = client.get(url("node", testbed, dev_eui=big_testbed[5].dev_eui)).content.decode()
    assert "10 configurations of this node" in page
    with django_assert_max_num_queries(9 + 2):
        page = client.get(url("overview", testbed)).content.decode()
    assert page.count('<a class="node ') == 1000
    with django_assert_max_num_queries(6):
        states = client.get(url("node-states", testbed), {"dev_eui": [n.dev_eui for n in big_testbed[:200]]}).json()
    assert len(states["states"]) == 200


# --- editing


@pytest.mark.django_db
def test_a_manager_moves_and_renames_a_node(users, testbed, nodes):
    client = browser(users["manager"])
    page = client.get(url("node", testbed, dev_eui=nodes[0].dev_eui)).content.decode()
    assert 'name="edit-x" value="0.75"' in page
    data = {
        "edit-name": "door",
        "edit-x": "4.5",
        "edit-y": "1",
        "edit-description": "by the door",
        "edit-enabled": "on",
    }
    answer = client.post(url("node-edit", testbed, dev_eui=nodes[0].dev_eui), data)
    node = Node.objects.get(pk=nodes[0].pk)
    assert answer.status_code == 302 and (node.name, node.x, node.y, node.description) == (
        "door",
        4.5,
        1.0,
        "by the door",
    )
    assert TraceEvent.objects.filter(kind="node.updated").exists()


@pytest.mark.django_db
def test_an_edit_is_refused_beside_the_field_and_keeps_what_was_typed(users, testbed, nodes):
    data = {"edit-name": "node-2", "edit-x": "2", "edit-y": "0", "edit-enabled": "on"}
    answer = browser(users["manager"]).post(url("node-edit", testbed, dev_eui=nodes[0].dev_eui), data)
    page = answer.content.decode()
    assert answer.status_code == 400 and 'value="node-2"' in page
    field = page.split('class="field field-name"', 1)[1].split('class="field field-', 1)[0]
    assert "Node with this Testbed and Name already exists." in field
    assert Node.objects.get(pk=nodes[0].pk).name == "node-1"
    data = {"edit-name": "node-1", "edit-join_eui": "zz", "edit-enabled": "on"}
    page = browser(users["manager"]).post(url("node-edit", testbed, dev_eui=nodes[0].dev_eui), data).content.decode()
    field = page.split('class="field field-join_eui"', 1)[1].split('class="field field-', 1)[0]
    assert "zz is not an EUI-64" in field


@pytest.mark.django_db
def test_a_retired_node_is_not_edited(users, testbed, nodes, ns):
    services.retire_node(nodes[0], user=users["manager"])
    data = {"edit-name": "again", "edit-enabled": "on"}
    answer = browser(users["manager"]).post(url("node-edit", testbed, dev_eui=nodes[0].dev_eui), data)
    assert answer.status_code == 400 and services.RETIRED_NODE_UNCHANGED in answer.content.decode()
    assert Node.objects.get(pk=nodes[0].pk).name == "node-1"


@pytest.mark.django_db
@pytest.mark.parametrize("who", ["viewer", "operator"])
def test_only_managers_edit_nodes(users, testbed, nodes, who):
    page = browser(users[who]).get(url("node", testbed, dev_eui=nodes[0].dev_eui)).content.decode()
    article = "an" if who == "operator" else "a"
    reason = f"Only managers of Lab A can do this; you are {article} {who}."
    assert f'<fieldset class="plain" disabled title="{reason}">' in page
    answer = browser(users[who]).post(url("node-edit", testbed, dev_eui=nodes[0].dev_eui), {"edit-name": "x"})
    assert answer.status_code == 403 and Node.objects.get(pk=nodes[0].pk).name == "node-1"


@pytest.mark.django_db
def test_a_taken_name_is_told_beside_the_name(users, testbed, nodes, ns):
    answer = browser(users["manager"]).post(url("node-create", testbed), new_node(name="node-1"))
    field = answer.content.decode().split('class="field field-name"', 1)[1].split('class="field field-', 1)[0]
    assert answer.status_code == 400 and "Node with this Testbed and Name already exists." in field
