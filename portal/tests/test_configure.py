"""The configuration page with Django's test client: the form, the preview fragment, submitting,
cancelling, the role rules and the plain (no-script) POST."""

import re

import pytest
from django.test import Client
from django.urls import reverse
from django.utils import timezone

from configs import pacing
from configs.choices import State
from configs.models import Configuration, NodeConfiguration
from configs.services import PlanningError, create_configuration, plan_configuration


def client_of(user) -> Client:
    client = Client()
    client.force_login(user)
    return client


def url(testbed, name="configure", **kwargs):
    return reverse(f"portal:{name}", kwargs={"slug": testbed.slug, **kwargs})


def form_data(nodes, positions=None, **fields):
    """A POST as the page's form sends it: chosen nodes and every node's position number."""
    positions = positions or {node: index for index, node in enumerate(nodes, start=1)}
    data = {"modulation": "pwm", "nodes": [str(node.pk) for node in nodes], **fields}
    for node, position in positions.items():
        data[f"position_{node.pk}"] = str(position)
    return data


def slot(html: str, name: str) -> str:
    """The text of the error list beside a field (``<ul id="errors-NAME">``)."""
    match = re.search(rf'<ul class="errorlist" id="errors-{name}"[^>]*>(.*?)</ul>', html, re.S)
    assert match, f"no error slot {name}"
    return re.sub(r"<[^>]+>", " ", match.group(1))


def unescape(html: str) -> str:
    return html.replace("&#x27;", "'").replace("&quot;", '"').replace("&amp;", "&").replace("&lt;", "<")


# --- the page and the roles


@pytest.mark.django_db
def test_an_operator_gets_the_form_with_pwm_and_sine_tabs_every_node_and_an_enabled_submit(users, testbed, nodes):
    html = client_of(users["operator"]).get(url(testbed)).content.decode()
    assert 'name="modulation" value="pwm"' in html and 'name="modulation" value="sin"' in html
    for node in nodes:
        assert f'name="nodes" value="{node.pk}"' in html and f'name="position_{node.pk}"' in html
    assert re.search(r'<button type="submit" id="submit-configuration">', html)


@pytest.mark.django_db
def test_a_viewer_sees_the_page_but_submit_and_cancel_are_disabled_with_the_reason(users, testbed, nodes):
    create_configuration(
        testbed=testbed, user=users["operator"], modulation="pwm", nodes=nodes[:1], frequency_hz=250, duty_cycle_pct=50
    )
    html = unescape(client_of(users["viewer"]).get(url(testbed)).content.decode())
    reason = "Only operators and managers of Lab A can do this; you are a viewer."
    assert re.search(r'<button type="submit" id="submit-configuration" disabled title="' + re.escape(reason), html)
    assert re.search(r'class="danger" disabled title="' + re.escape(reason), html)
    assert html.count(reason) >= 4  # on hover (title) and written beside both controls


@pytest.mark.django_db
def test_a_viewer_who_posts_anyway_is_refused_with_the_reason_and_nothing_is_saved(users, testbed, nodes):
    answer = client_of(users["viewer"]).post(url(testbed), form_data(nodes, frequency_hz=300, duty_cycle_pct=50))
    assert answer.status_code == 403
    assert "you are a viewer" in unescape(answer.content.decode())
    assert not Configuration.objects.exists()


@pytest.mark.django_db
@pytest.mark.parametrize("who", ["operator", "manager"])
def test_operators_and_managers_configure(users, testbed, nodes, who):
    answer = client_of(users[who]).post(url(testbed), form_data(nodes[:1], frequency_hz=300, duty_cycle_pct=50))
    assert answer.status_code == 302
    assert Configuration.objects.get().created_by == users[who]


# --- submitting without a script


@pytest.mark.django_db
def test_a_plain_post_orders_the_nodes_by_their_position_numbers_and_steps_in_that_order(users, testbed, nodes):
    first, second, third = nodes
    data = form_data(nodes, {first: 3, second: 1, third: 2}, frequency_hz=200, duty_cycle_pct=40)
    data["step_frequency_hz"] = "100"
    client = client_of(users["operator"])
    answer = client.post(url(testbed), data)
    configuration = Configuration.objects.get()
    assert answer.status_code == 302 and answer["Location"].endswith(f"#configuration-{configuration.pk}")
    rows = configuration.node_configurations.order_by("position")
    assert [(row.node, row.frequency_hz, row.duty_cycle_pct) for row in rows] == [
        (second, 200, 40),
        (third, 300, 40),
        (first, 400, 40),
    ]
    assert configuration.node_order == [second.dev_eui, third.dev_eui, first.dev_eui]
    page = client.get(answer["Location"]).content.decode()
    assert f"Configuration #{configuration.pk} queued for 3 node(s)." in page


@pytest.mark.django_db
def test_only_the_chosen_nodes_are_configured_and_the_other_tab_s_fields_are_ignored(users, testbed, nodes):
    data = form_data([nodes[2]], {node: i for i, node in enumerate(nodes, 1)}, modulation="sin")
    data.update(frequency_hz="500", amplitude_pct="80", phase_deg="90", duty_cycle_pct="33", step_duty_cycle_pct="5")
    assert client_of(users["operator"]).post(url(testbed), data).status_code == 302
    row = NodeConfiguration.objects.get()
    assert (row.node, row.modulation, row.frequency_hz, row.amplitude_pct, row.phase_deg, row.duty_cycle_pct) == (
        nodes[2],
        "sin",
        500,
        80,
        90,
        None,
    )


@pytest.mark.django_db
def test_the_planning_service_s_refusal_is_shown_beside_the_field_with_its_own_message_and_input_kept(
    users, testbed, nodes
):
    answer = client_of(users["operator"]).post(url(testbed), form_data(nodes[:2], frequency_hz=0, duty_cycle_pct=50))
    assert answer.status_code == 200 and not Configuration.objects.exists()
    with pytest.raises(PlanningError) as refused:  # what the service itself says
        create_configuration(
            testbed=testbed, user=None, modulation="pwm", nodes=nodes[:2], frequency_hz=0, duty_cycle_pct=50
        )
    html = unescape(answer.content.decode())
    beside = slot(html, "frequency_hz")
    assert refused.value.errors["frequency_hz"]
    for message in refused.value.errors["frequency_hz"]:
        assert message in beside
    assert slot(html, "duty_cycle_pct").strip() == ""
    assert 'name="frequency_hz" id="id_frequency_hz" value="0"' in html  # what was typed is kept


@pytest.mark.django_db
def test_a_clash_with_another_node_s_light_refuses_the_post_and_names_that_node_beside_the_nodes(users, testbed, nodes):
    create_configuration(
        testbed=testbed, user=users["operator"], modulation="pwm", nodes=[nodes[0]], frequency_hz=700, duty_cycle_pct=20
    )
    answer = client_of(users["operator"]).post(url(testbed), form_data([nodes[1]], frequency_hz=700, duty_cycle_pct=20))
    assert Configuration.objects.count() == 1
    beside = unescape(slot(answer.content.decode(), "nodes"))
    assert f"the same fingerprint as node-1 ({nodes[0].dev_eui}), which already shows it" in beside
    # Allowed as a duplicate, it goes through.
    data = form_data([nodes[1]], frequency_hz=700, duty_cycle_pct=20, allow_duplicates="on")
    assert client_of(users["operator"]).post(url(testbed), data).status_code == 302


@pytest.mark.django_db
def test_two_nodes_with_one_position_or_a_chosen_node_without_one_are_errors_beside_the_nodes(users, testbed, nodes):
    client = client_of(users["operator"])
    same = client.post(url(testbed), form_data(nodes[:2], {nodes[0]: 2, nodes[1]: 2}, frequency_hz=1, duty_cycle_pct=1))
    assert "node-1 and node-2 both have position 2" in slot(same.content.decode(), "nodes")
    data = form_data(nodes[:2], frequency_hz=1, duty_cycle_pct=1)
    data[f"position_{nodes[1].pk}"] = ""
    assert "Give node-2 a position" in slot(client.post(url(testbed), data).content.decode(), "nodes")
    assert not Configuration.objects.exists()


@pytest.mark.django_db
def test_no_node_chosen_is_the_service_s_own_message(users, testbed, nodes):
    answer = client_of(users["operator"]).post(url(testbed), form_data([], frequency_hz=300, duty_cycle_pct=50))
    assert "Name at least one node." in slot(answer.content.decode(), "nodes")


@pytest.mark.django_db
def test_a_frequency_that_is_not_a_number_is_refused_beside_it(users, testbed, nodes):
    answer = client_of(users["operator"]).post(
        url(testbed), form_data(nodes[:1], frequency_hz="fast", duty_cycle_pct=5)
    )
    assert "Enter a whole number." in slot(answer.content.decode(), "frequency_hz")


# --- the preview fragment


@pytest.mark.django_db
def test_the_preview_shows_each_node_s_resolved_light_in_order_and_saves_nothing(users, testbed, nodes):
    first, second, third = nodes
    data = form_data(nodes, {first: 2, second: 3, third: 1}, frequency_hz=1000, duty_cycle_pct=10)
    data.update(step_frequency_hz="250", step_duty_cycle_pct="5")
    answer = client_of(users["operator"]).post(url(testbed, "configure-preview"), data, HTTP_HX_REQUEST="true")
    html = answer.content.decode()
    order = re.findall(r'<tr data-node="(\d+)"', html)
    assert order == [str(third.pk), str(first.pk), str(second.pk)]
    frequencies = re.findall(r'data-param="frequency_hz">(\d+)<', html)
    duties = re.findall(r'data-param="duty_cycle_pct">(\d+)<', html)
    assert frequencies == ["1000", "1250", "1500"] and duties == ["10", "15", "20"]
    assert "Ready to submit: 3 downlink(s)" in html
    assert not Configuration.objects.exists() and not NodeConfiguration.objects.exists()


@pytest.mark.django_db
def test_the_preview_names_a_clash_with_the_node_that_already_shows_the_fingerprint(users, testbed, nodes):
    create_configuration(
        testbed=testbed,
        user=users["operator"],
        modulation="sin",
        nodes=[nodes[0]],
        frequency_hz=400,
        amplitude_pct=50,
        phase_deg=0,
    )
    data = form_data(nodes[1:], modulation="sin", frequency_hz=300, amplitude_pct=50, step_frequency_hz="100")
    html = unescape(client_of(users["operator"]).post(url(testbed, "configure-preview"), data).content.decode())
    # node-2 gets 300 Hz (unique), node-3 gets 400 Hz: node-1's fingerprint.
    assert html.count("✓ unique") == 1 and html.count("⚠ clash") == 1
    assert f"same fingerprint as node-1 ({nodes[0].dev_eui}), which already shows it" in html
    assert "node-3" in slot(html, "nodes") and "allow duplicates" in slot(html, "nodes")
    assert Configuration.objects.count() == 1


@pytest.mark.django_db
def test_the_preview_names_a_clash_inside_the_request(users, testbed, nodes):
    data = form_data(nodes[:2], frequency_hz=300, duty_cycle_pct=50)  # no step: both the same
    html = unescape(client_of(users["operator"]).post(url(testbed, "configure-preview"), data).content.decode())
    assert f"same fingerprint as node-1 ({nodes[0].dev_eui}) in this request" in html


@pytest.mark.django_db
def test_the_preview_puts_each_error_beside_its_field_out_of_band_and_clears_the_others(users, testbed, nodes):
    data = form_data(nodes[:2], frequency_hz=100, duty_cycle_pct=95, step_duty_cycle_pct="10")
    html = unescape(client_of(users["operator"]).post(url(testbed, "configure-preview"), data).content.decode())
    plan = plan_configuration(
        testbed=testbed,
        modulation="pwm",
        nodes=nodes[:2],
        frequency_hz=100,
        duty_cycle_pct=95,
        step={"duty_cycle_pct": 10},
    )
    (message,) = plan.errors["duty_cycle_pct"]
    assert "node-2" in message
    assert re.search(
        r'<ul class="errorlist" id="errors-duty_cycle_pct" hx-swap-oob="true"><li>' + re.escape(message), html
    )
    # Every other slot is swapped in empty, so an error fixed disappears.
    assert '<ul class="errorlist" id="errors-frequency_hz" hx-swap-oob="true"></ul>' in html
    assert "✕ out of range" in html  # the row of the node whose duty is out of range


@pytest.mark.django_db
def test_a_viewer_may_preview_which_saves_nothing(users, testbed, nodes):
    data = form_data(nodes[:1], frequency_hz=300, duty_cycle_pct=50)
    answer = client_of(users["viewer"]).post(url(testbed, "configure-preview"), data)
    assert answer.status_code == 200 and "Ready to submit" in answer.content.decode()


@pytest.mark.django_db
def test_the_preview_of_a_non_member_is_404(users, testbed, nodes):
    answer = client_of(users["outsider"]).post(url(testbed, "configure-preview"), form_data(nodes, frequency_hz=1))
    assert answer.status_code == 404


# --- following and cancelling


@pytest.mark.django_db
def test_the_rows_fragment_shows_every_node_s_state_and_when_the_last_is_expected_through(users, testbed, nodes):
    configuration = create_configuration(
        testbed=testbed,
        user=users["operator"],
        modulation="pwm",
        nodes=nodes,
        frequency_hz=900,
        duty_cycle_pct=50,
        step={"frequency_hz": 10},
    )
    rows = list(configuration.node_configurations.order_by("position"))
    NodeConfiguration.objects.filter(pk=rows[0].pk).update(state=State.APPLIED, achieved_frequency_mhz=900_000)
    html = client_of(users["viewer"]).get(url(testbed, "configure-rows")).content.decode()
    states = re.findall(r'<tr data-row="(\d+)" data-state="(\w+)"', html)
    assert states == [(str(rows[0].pk), "applied"), (str(rows[1].pk), "queued"), (str(rows[2].pk), "queued")]
    end = timezone.localtime(pacing.expected_completion(rows))
    assert f'Expected through by <time datetime="{end.isoformat()}">{end:%H:%M:%S}' in html
    assert "1 applied · 0 failed · 2 on the way" in html and "generates 900" in html


@pytest.mark.django_db
def test_an_operator_cancels_the_queued_rows(users, testbed, nodes):
    configuration = create_configuration(
        testbed=testbed,
        user=users["operator"],
        modulation="pwm",
        nodes=nodes,
        frequency_hz=800,
        duty_cycle_pct=50,
        step={"frequency_hz": 10},
    )
    client = client_of(users["operator"])
    answer = client.post(url(testbed, "configure-cancel", pk=configuration.pk))
    assert answer.status_code == 302
    assert set(configuration.node_configurations.values_list("state", "reason")) == {
        ("failed", "cancelled by operator")
    }
    page = client.get(answer["Location"]).content.decode()
    assert f"Configuration #{configuration.pk}: 3 queued downlink(s) cancelled." in page
    assert "Nothing is still queued." in page  # the button is disabled, and says why


@pytest.mark.django_db
def test_a_viewer_cannot_cancel(users, testbed, nodes):
    configuration = create_configuration(
        testbed=testbed,
        user=users["operator"],
        modulation="pwm",
        nodes=nodes,
        frequency_hz=800,
        duty_cycle_pct=50,
        step={"frequency_hz": 10},
    )
    answer = client_of(users["viewer"]).post(url(testbed, "configure-cancel", pk=configuration.pk))
    assert answer.status_code == 403 and "you are a viewer" in unescape(answer.content.decode())
    assert set(configuration.node_configurations.values_list("state", flat=True)) == {"queued"}


@pytest.mark.django_db
def test_a_configuration_of_another_testbed_cannot_be_cancelled_from_this_one(users, testbed, other_testbed):
    from nodes.models import Node

    node = Node.objects.create(testbed=other_testbed, name="far", dev_eui="70b3d57ed00000ff")
    elsewhere = create_configuration(
        testbed=other_testbed, user=None, modulation="pwm", nodes=[node], frequency_hz=800, duty_cycle_pct=50
    )
    answer = client_of(users["operator"]).post(url(testbed, "configure-cancel", pk=elsewhere.pk))
    assert answer.status_code == 404
    assert elsewhere.node_configurations.get().state == "queued"
