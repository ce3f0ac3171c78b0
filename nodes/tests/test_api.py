import pytest
from django.db import connection
from django.test.utils import CaptureQueriesContext

from nodes.models import Membership, Node
from vlp_site.trace.models import TraceEvent


def test_a_manager_creates_a_node_with_a_dev_eui_typed_with_separators(manager_client, testbed):
    response = manager_client.post(
        "/api/v1/nodes/",
        {"testbed": "lab-a", "name": "n9", "dev_eui": "70-B3-D5-7E-D0-00-00-09", "x": 1.5, "y": 0.75, "z": 2.4},
        format="json",
    )
    assert response.status_code == 201, response.content
    assert response.json()["dev_eui"] == "70b3d57ed0000009"
    node = Node.objects.get(name="n9")
    assert (node.dev_eui, node.x, node.created_by.username) == ("70b3d57ed0000009", 1.5, "manager")
    assert TraceEvent.objects.filter(kind="node.added", testbed=testbed).exists()


def test_it_rejects_a_duplicate_dev_eui_with_a_field_message(manager_client, nodes):
    response = manager_client.post(
        "/api/v1/nodes/", {"testbed": "lab-a", "name": "dup", "dev_eui": nodes[0].dev_eui.upper()}, format="json"
    )
    assert response.status_code == 400
    assert "dev_eui" in response.json()
    assert Node.objects.count() == 3


def test_it_rejects_a_duplicate_name_within_the_testbed(manager_client, nodes):
    response = manager_client.post(
        "/api/v1/nodes/", {"testbed": "lab-a", "name": "node-1", "dev_eui": "00000000000000aa"}, format="json"
    )
    assert response.status_code == 400
    assert "node-1" not in [n.dev_eui for n in Node.objects.all()] and Node.objects.count() == 3


@pytest.mark.parametrize("bad", ["1234", "zzzzzzzzzzzzzzzz", "", None])
def test_it_rejects_a_malformed_dev_eui(manager_client, testbed, bad):
    response = manager_client.post("/api/v1/nodes/", {"testbed": "lab-a", "name": "x", "dev_eui": bad}, format="json")
    assert response.status_code == 400 and "dev_eui" in response.json()


def test_a_node_is_found_by_its_dev_eui_in_any_spelling(manager_client, nodes):
    response = manager_client.get("/api/v1/nodes/70-B3-D5-7E-D0-00-00-01/")
    assert response.status_code == 200 and response.json()["name"] == "node-1"


def test_a_node_keeps_its_dev_eui_and_testbed_on_update(manager_client, nodes, other_testbed):
    response = manager_client.patch(
        f"/api/v1/nodes/{nodes[0].dev_eui}/",
        {"dev_eui": "ffffffffffffffff", "testbed": "lab-b", "enabled": False},
        format="json",
    )
    assert response.status_code == 200
    nodes[0].refresh_from_db()
    assert (nodes[0].dev_eui, nodes[0].testbed.slug, nodes[0].enabled) == ("70b3d57ed0000001", "lab-a", False)


def test_nodes_filter_by_testbed_enabled_and_search(manager_client, nodes):
    Node.objects.filter(pk=nodes[2].pk).update(enabled=False)
    assert manager_client.get("/api/v1/nodes/?enabled=false").json()["count"] == 1
    assert manager_client.get("/api/v1/nodes/?testbed=lab-a").json()["count"] == 3
    assert manager_client.get("/api/v1/nodes/?testbed=lab-b").json()["count"] == 0
    assert [n["name"] for n in manager_client.get("/api/v1/nodes/?search=node-2").json()["results"]] == ["node-2"]
    assert manager_client.get("/api/v1/nodes/?search=ed0000003").json()["count"] == 1
    assert manager_client.get("/api/v1/nodes/?dev_eui=70:B3:D5:7E:D0:00:00:01").json()["count"] == 1


def test_lists_are_paginated(manager_client, testbed):
    Node.objects.bulk_create(Node(testbed=testbed, name=f"n{i:03}", dev_eui=f"{i:016x}") for i in range(60))
    page = manager_client.get("/api/v1/nodes/").json()
    assert (page["count"], len(page["results"]), page["next"] is not None) == (60, 50, True)
    assert len(manager_client.get("/api/v1/nodes/?page_size=500").json()["results"]) == 60


@pytest.mark.parametrize(
    "path",
    [
        "/api/v1/nodes/",
        "/api/v1/testbeds/",
        "/api/v1/configurations/",
        "/api/v1/trace/",
        "/api/v1/testbeds/lab-a/members/",
        "/api/v1/testbeds/lab-a/lights/",
        "/api/v1/nodes/0000000000000001/configurations/",
    ],
)
def test_the_query_count_of_a_list_does_not_grow_with_its_rows(manager_client, testbed, users, path):
    from configs.services import create_configuration

    def grow(start, count):
        nodes = [
            Node.objects.create(testbed=testbed, name=f"g{i}", dev_eui=f"{i:016x}") for i in range(start, start + count)
        ]
        create_configuration(
            testbed=testbed,
            user=users["manager"],
            modulation="pwm",
            nodes=nodes,
            frequency_hz=100 + start,
            duty_cycle_pct=50,
            step={"frequency_hz": 1},
        )
        from django.contrib.auth import get_user_model

        for i in range(start, start + count):
            Membership.objects.create(
                testbed=testbed, user=get_user_model().objects.create(username=f"m{i}"), role="viewer"
            )

    def queries():
        with CaptureQueriesContext(connection) as captured:
            assert manager_client.get(path).status_code == 200
        return len(captured)

    grow(1, 2)
    few = queries()
    grow(100, 20)
    assert queries() == few


def test_a_manager_adds_changes_and_removes_a_member(manager_client, testbed, users):
    assert (
        manager_client.post(
            "/api/v1/testbeds/lab-a/members/", {"username": "outsider", "role": "viewer"}, format="json"
        ).status_code
        == 201
    )
    assert (
        manager_client.patch("/api/v1/testbeds/lab-a/members/outsider/", {"role": "operator"}, format="json").json()[
            "role"
        ]
        == "operator"
    )
    assert manager_client.delete("/api/v1/testbeds/lab-a/members/outsider/").status_code == 204
    assert not Membership.objects.filter(user=users["outsider"]).exists()
    kinds = list(TraceEvent.objects.order_by("pk").values_list("kind", flat=True))
    assert kinds == ["member.changed", "member.changed", "member.removed"]


def test_adding_an_existing_member_again_is_refused(manager_client, users):
    response = manager_client.post("/api/v1/testbeds/lab-a/members/", {"username": "viewer", "role": "manager"})
    assert response.status_code == 400 and "username" in response.json()


def test_the_last_manager_cannot_be_demoted_or_removed(manager_client, users):
    assert manager_client.patch("/api/v1/testbeds/lab-a/members/manager/", {"role": "viewer"}).status_code == 400
    assert manager_client.delete("/api/v1/testbeds/lab-a/members/manager/").status_code == 400
    assert Membership.objects.get(user=users["manager"]).role == "manager"


def test_a_testbed_lists_your_role_and_its_node_count(client_for, users, nodes):
    body = client_for(users["operator"]).get("/api/v1/testbeds/").json()["results"]
    assert [(t["slug"], t["my_role"], t["node_count"]) for t in body] == [("lab-a", "operator", 3)]


def test_staff_creating_a_testbed_become_its_manager(client_for, users):
    response = client_for(users["staff"]).post("/api/v1/testbeds/", {"name": "Lab Z", "slug": "lab-z"}, format="json")
    assert response.status_code == 201
    assert Membership.objects.get(testbed__slug="lab-z").role == "manager"


def test_a_testbed_with_nodes_cannot_be_deleted(client_for, users, nodes):
    response = client_for(users["staff"]).delete("/api/v1/testbeds/lab-a/")
    assert response.status_code == 400 and "nodes" in response.json()


def test_a_user_exchanges_a_password_for_a_token_and_uses_it(client, users):
    response = client.post("/api/v1/auth/token/", {"username": "viewer", "password": "pw-viewer"})
    assert response.status_code == 200
    token = response.json()["token"]
    listed = client.get("/api/v1/testbeds/", HTTP_AUTHORIZATION=f"Token {token}")
    assert listed.status_code == 200 and listed.json()["count"] == 1


def test_a_token_request_reads_the_token_and_its_user_in_one_query(client, users, django_assert_num_queries):
    from rest_framework.authtoken.models import Token

    token = Token.objects.create(user=users["viewer"])
    # The token with its user, joined; then the broker endpoint's "member of a testbed" check.
    with django_assert_num_queries(2):
        response = client.get("/api/v1/broker/", HTTP_AUTHORIZATION=f"Token {token.key}")
    assert response.status_code == 200


def test_an_unknown_token_or_an_inactive_user_is_refused_with_a_reason(client, users):
    from rest_framework.authtoken.models import Token

    unknown = client.get("/api/v1/testbeds/", HTTP_AUTHORIZATION="Token " + "0" * 40)
    assert unknown.status_code == 401 and unknown.json()["detail"] == "Invalid token."
    token = Token.objects.create(user=users["viewer"])
    users["viewer"].is_active = False
    users["viewer"].save()
    inactive = client.get("/api/v1/testbeds/", HTTP_AUTHORIZATION=f"Token {token.key}")
    assert inactive.status_code == 401 and inactive.json()["detail"] == "User inactive or deleted."


def test_a_wrong_password_gets_a_field_level_error(client, users):
    response = client.post("/api/v1/auth/token/", {"username": "viewer", "password": "nope"})
    assert response.status_code == 400 and "non_field_errors" in response.json()


def test_the_token_endpoint_is_throttled(client, users, settings):
    statuses = [
        client.post("/api/v1/auth/token/", {"username": "viewer", "password": "x"}).status_code for _ in range(25)
    ]
    assert statuses[0] == 400 and statuses[-1] == 429


def test_an_unknown_node_answers_json_404(manager_client):
    response = manager_client.get("/api/v1/nodes/0000000000000000/")
    assert response.status_code == 404 and response["Content-Type"] == "application/json"


def test_creating_a_testbed_answers_with_its_node_count_and_the_creators_role(client_for, users):
    response = client_for(users["staff"]).post("/api/v1/testbeds/", {"name": "Lab Y", "slug": "lab-y"}, format="json")
    assert response.status_code == 201
    assert (response.json()["node_count"], response.json()["my_role"]) == (0, "manager")
    assert response.json() == client_for(users["staff"]).get("/api/v1/testbeds/lab-y/").json()


def test_patching_a_member_without_a_role_changes_nothing_and_is_no_error(manager_client, users):
    response = manager_client.patch("/api/v1/testbeds/lab-a/members/viewer/", {}, format="json")
    assert response.status_code == 200 and response.json()["role"] == "viewer"
    assert manager_client.put("/api/v1/testbeds/lab-a/members/viewer/", {}, format="json").status_code == 400
