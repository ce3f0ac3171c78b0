"""The overview: the room map with every node's state, the robot's trail, your testbeds."""

import datetime as dt
import re

import pytest
from django.test import Client
from django.urls import reverse
from django.utils import timezone

from configs.models import NodeConfiguration
from configs.services import create_configuration
from detection.models import Capture
from nodes.models import Node, Testbed
from portal.node_states import BATTERY_LOW_MV, SILENT_AFTER_S


def browser(user) -> Client:
    client = Client()
    client.force_login(user)
    return client


def overview_url(testbed):
    return reverse("portal:overview", kwargs={"slug": testbed.slug})


def glyph(page: str, dev_eui: str) -> str:
    """The map's <a> element of one node."""
    match = re.search(rf'<a class="node [^"]*"[^>]*data-dev-eui="{dev_eui}".*?</a>', page)
    assert match, f"no glyph for {dev_eui}"
    return match.group(0)


def apply(row: NodeConfiguration) -> None:
    NodeConfiguration.objects.filter(pk=row.pk).update(state="applied", applied_at=timezone.now())


@pytest.mark.django_db
def test_every_placed_node_is_a_link_to_its_page_at_its_position(users, testbed, nodes):
    page = browser(users["viewer"]).get(overview_url(testbed)).content.decode()
    assert page.count('<a class="node ') == 3
    for node in nodes:
        element = glyph(page, node.dev_eui)
        assert f'href="{reverse("portal:node", kwargs={"slug": testbed.slug, "dev_eui": node.dev_eui})}"' in element
        assert node.name in element
    # node-1 at x 0.75 and node-3 at x 2.25 lie 1.5 m apart on the plan, at the same height
    centres = [re.search(r"translate\(([\d.]+) ([\d.]+)\)", glyph(page, n.dev_eui)).groups() for n in nodes]
    assert float(centres[2][0]) - float(centres[0][0]) == pytest.approx(1.5)
    assert centres[0][1] == centres[2][1]


@pytest.mark.django_db
def test_a_node_shows_its_current_light_and_the_one_on_its_way(users, testbed, nodes):
    operator = users["operator"]
    first = create_configuration(
        testbed=testbed, user=operator, modulation="pwm", nodes=[nodes[0]], frequency_hz=200, duty_cycle_pct=50
    )
    apply(first.saved_rows[0])
    create_configuration(
        testbed=testbed, user=operator, modulation="pwm", nodes=[nodes[0]], frequency_hz=300, duty_cycle_pct=50
    )
    off = create_configuration(testbed=testbed, user=operator, modulation="off", nodes=[nodes[1]])
    apply(off.saved_rows[0])
    page = browser(users["viewer"]).get(overview_url(testbed)).content.decode()
    lit = glyph(page, nodes[0].dev_eui)
    assert "light-lit" in lit and "pending pending-queued" in lit
    assert "PWM 200 Hz, 50 %" in lit and "about to show PWM 300 Hz, 50 % (queued)" in lit
    dark = glyph(page, nodes[1].dev_eui)
    assert "light-off" in dark and "pending" not in dark.split('"')[1]
    assert "light-unknown" in glyph(page, nodes[2].dev_eui) and "never configured" in glyph(page, nodes[2].dev_eui)
    assert "1 lit, 1 off" in page and "1 never configured" in page


@pytest.mark.django_db
def test_last_seen_and_battery_are_told_in_words_and_classes(users, testbed, nodes):
    now = timezone.now()
    Node.objects.filter(pk=nodes[0].pk).update(last_seen_at=now, battery_mv=BATTERY_LOW_MV - 1)
    Node.objects.filter(pk=nodes[1].pk).update(
        last_seen_at=now - dt.timedelta(seconds=SILENT_AFTER_S + 60), battery_mv=3300
    )
    Node.objects.filter(pk=nodes[2].pk).update(enabled=False)
    page = browser(users["viewer"]).get(overview_url(testbed)).content.decode()
    recent = glyph(page, nodes[0].dev_eui)
    assert "seen-recent" in recent and "battery-low" in recent and f"battery {BATTERY_LOW_MV - 1} mV (low)" in recent
    silent = glyph(page, nodes[1].dev_eui)
    assert "seen-silent" in silent and "silent, last seen" in silent and "battery 3300 mV" in silent
    disabled = glyph(page, nodes[2].dev_eui)
    assert "disabled" in disabled and "never seen" in disabled and "battery unknown" in disabled


@pytest.mark.django_db
def test_retired_nodes_are_not_on_the_map_and_unplaced_ones_are_listed(users, testbed, nodes):
    Node.objects.filter(pk=nodes[0].pk).update(retired_at=timezone.now())
    Node.objects.filter(pk=nodes[1].pk).update(x=None)
    page = browser(users["viewer"]).get(overview_url(testbed)).content.decode()
    assert nodes[0].dev_eui not in page
    assert page.count('<a class="node ') == 1
    assert "Nodes without a position" in page and nodes[1].name in page


@pytest.mark.django_db
def test_the_robot_is_drawn_at_its_latest_pose_with_its_trail(users, testbed, nodes):
    for x in (0.5, 1.0, 1.5):
        Capture.objects.create(
            testbed=testbed,
            source="upload",
            state="done",
            result={"detections": [], "pose": {"x": x, "y": 0.0, "yaw": 0}},
        )
    Capture.objects.create(testbed=testbed, source="upload", state="done", result={"detections": [], "pose": None})
    Capture.objects.create(testbed=testbed, source="upload", state="failed", reason="no frame")
    page = browser(users["viewer"]).get(overview_url(testbed)).content.decode()
    points = re.search(r'<polyline class="trail" points="([^"]*)"', page).group(1).split()
    assert len(points) == 3
    xs = [float(point.split(",")[0]) for point in points]
    assert xs[1] - xs[0] == pytest.approx(0.5) and xs[2] - xs[1] == pytest.approx(0.5)
    assert '<path class="pose"' in page and "Robot at x=1.50 m, y=0.00 m, heading 0°" in page


@pytest.mark.django_db
def test_without_captures_there_is_no_robot_and_the_page_says_so(users, testbed, nodes):
    page = browser(users["viewer"]).get(overview_url(testbed)).content.decode()
    assert '<g class="robot" hidden>' in page and "No capture has located the robot yet." in page


@pytest.mark.django_db
def test_the_page_lists_your_testbeds_with_your_role(users, testbed, other_testbed, make_user):
    from nodes.models import Membership

    Membership.objects.create(user=users["operator"], testbed=other_testbed, role="viewer")
    unrelated = Testbed.objects.create(name="Lab C", slug="lab-c")
    page = browser(users["operator"]).get(overview_url(testbed)).content.decode()
    section = page.split('id="your-testbeds"', 1)[1]
    assert "Lab A" in section and "Lab B" in section and unrelated.name not in section
    assert reverse("portal:overview", kwargs={"slug": other_testbed.slug}) in section
    assert re.search(r"Lab B</a>\s*<span class=\"role role-viewer\">viewer</span>", section)
    assert re.search(r"Lab A</strong>\s*<span class=\"role role-operator\">operator</span>", section)


@pytest.mark.django_db
def test_an_htmx_request_gets_the_map_alone(users, testbed, nodes):
    answer = browser(users["viewer"]).get(overview_url(testbed), HTTP_HX_REQUEST="true")
    page = answer.content.decode()
    assert page.lstrip().startswith('<section class="card map-card" id="room"') and "<html" not in page


@pytest.mark.django_db
def test_the_page_is_live(users, testbed, nodes):
    page = browser(users["viewer"]).get(overview_url(testbed)).content.decode()
    assert "portal/inventory.js" in page and "portal/live.js" in page
    assert f'data-states-url="{reverse("portal:node-states", kwargs={"slug": testbed.slug})}"' in page


@pytest.mark.django_db
def test_names_and_descriptions_are_escaped_on_the_map(users, testbed):
    Node.objects.create(testbed=testbed, name='<script>alert("x")</script>', dev_eui="70b3d57ed0000099", x=1, y=1)
    page = browser(users["viewer"]).get(overview_url(testbed)).content.decode()
    assert '<script>alert("x")' not in page and "&lt;script&gt;" in page


@pytest.mark.django_db
def test_the_overview_of_a_thousand_nodes_takes_a_fixed_number_of_queries(
    users, testbed, django_assert_max_num_queries
):
    many = Node.objects.bulk_create(
        Node(testbed=testbed, name=f"n{i:04}", dev_eui=f"70b3d57e{i:08x}", x=i % 40 * 0.5, y=i // 40 * 0.5)
        for i in range(1000)
    )
    create_configuration(
        testbed=testbed,
        user=users["operator"],
        modulation="pwm",
        nodes=many[:200],
        frequency_hz=100,
        duty_cycle_pct=50,
        step={"frequency_hz": 10},
    )
    client = browser(users["viewer"])
    with django_assert_max_num_queries(9 + 2):  # +2: the header's status lights (last uplink, robot)
        page = client.get(overview_url(testbed)).content.decode()
    assert page.count('<a class="node ') == 1000
    assert page.count("pending pending-queued") == 200
