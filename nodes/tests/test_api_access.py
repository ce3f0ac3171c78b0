"""Every endpoint for every role: viewers read, operators configure, managers manage, staff do all.

An object of a testbed the user is not a member of answers 404, never 403.
"""

import pytest

from configs import services as config_services
from nodes.models import Membership, Node, Testbed

ROLES = ["anonymous", "outsider", "viewer", "operator", "manager", "staff"]
A = "70b3d57ed0000001"  # nodes fixture: node-1


def _node_body():
    return {"testbed": "lab-a", "name": "new", "dev_eui": "70-B3-D5-7E-D0-00-FF-01"}


def _config_body():
    return {"testbed": "lab-a", "modulation": "pwm", "nodes": [A], "frequency_hz": 200, "duty_cycle_pct": 50}


# (method, path, body, {role: expected status})
MATRIX = [
    (
        "get",
        "/api/v1/testbeds/",
        None,
        dict(anonymous=401, outsider=200, viewer=200, operator=200, manager=200, staff=200),
    ),
    (
        "get",
        "/api/v1/testbeds/lab-a/",
        None,
        dict(anonymous=401, outsider=404, viewer=200, operator=200, manager=200, staff=200),
    ),
    (
        "patch",
        "/api/v1/testbeds/lab-a/",
        {"description": "x"},
        dict(anonymous=401, outsider=404, viewer=403, operator=403, manager=200, staff=200),
    ),
    (
        "post",
        "/api/v1/testbeds/",
        {"name": "Lab C", "slug": "lab-c"},
        dict(anonymous=401, outsider=403, viewer=403, operator=403, manager=403, staff=201),
    ),
    (
        "delete",
        "/api/v1/testbeds/empty/",
        None,
        dict(anonymous=401, outsider=404, viewer=403, operator=403, manager=403, staff=204),
    ),
    (
        "get",
        "/api/v1/testbeds/lab-a/members/",
        None,
        dict(anonymous=401, outsider=404, viewer=200, operator=200, manager=200, staff=200),
    ),
    (
        "post",
        "/api/v1/testbeds/lab-a/members/",
        {"username": "newcomer", "role": "viewer"},
        dict(anonymous=401, outsider=404, viewer=403, operator=403, manager=201, staff=201),
    ),
    (
        "patch",
        "/api/v1/testbeds/lab-a/members/viewer/",
        {"role": "operator"},
        dict(anonymous=401, outsider=404, viewer=403, operator=403, manager=200, staff=200),
    ),
    (
        "delete",
        "/api/v1/testbeds/lab-a/members/operator/",
        None,
        dict(anonymous=401, outsider=404, viewer=403, operator=403, manager=204, staff=204),
    ),
    (
        "get",
        "/api/v1/nodes/",
        None,
        dict(anonymous=401, outsider=200, viewer=200, operator=200, manager=200, staff=200),
    ),
    (
        "get",
        f"/api/v1/nodes/{A}/",
        None,
        dict(anonymous=401, outsider=404, viewer=200, operator=200, manager=200, staff=200),
    ),
    (
        "post",
        "/api/v1/nodes/",
        _node_body(),
        dict(anonymous=401, outsider=400, viewer=403, operator=403, manager=201, staff=201),
    ),
    (
        "patch",
        f"/api/v1/nodes/{A}/",
        {"description": "x"},
        dict(anonymous=401, outsider=404, viewer=403, operator=403, manager=200, staff=200),
    ),
    (
        "delete",
        f"/api/v1/nodes/{A}/",
        None,
        dict(anonymous=401, outsider=404, viewer=403, operator=403, manager=204, staff=204),
    ),
    (
        "get",
        f"/api/v1/nodes/{A}/configurations/",
        None,
        dict(anonymous=401, outsider=404, viewer=200, operator=200, manager=200, staff=200),
    ),
    (
        "get",
        "/api/v1/configurations/",
        None,
        dict(anonymous=401, outsider=200, viewer=200, operator=200, manager=200, staff=200),
    ),
    (
        "get",
        "/api/v1/configurations/{config}/",
        None,
        dict(anonymous=401, outsider=404, viewer=200, operator=200, manager=200, staff=200),
    ),
    (
        "post",
        "/api/v1/configurations/",
        _config_body(),
        dict(anonymous=401, outsider=400, viewer=403, operator=201, manager=201, staff=201),
    ),
    (
        "get",
        "/api/v1/trace/",
        None,
        dict(anonymous=401, outsider=200, viewer=200, operator=200, manager=200, staff=200),
    ),
    (
        "get",
        "/api/v1/testbeds/lab-a/lights/",
        None,
        dict(anonymous=401, outsider=404, viewer=200, operator=200, manager=200, staff=200),
    ),
    ("get", "/api/schema/", None, dict(anonymous=200, outsider=200, viewer=200, operator=200, manager=200, staff=200)),
]


def _cases():
    for method, path, body, expected in MATRIX:
        for role in ROLES:
            yield pytest.param(method, path, body, role, expected[role], id=f"{role} {method.upper()} {path}")


@pytest.fixture
def world(users, nodes, make_user, testbed):
    empty = Testbed.objects.create(name="Empty", slug="empty")
    for role in ("viewer", "operator", "manager"):
        Membership.objects.create(user=users[role], testbed=empty, role=role)
    make_user("newcomer")
    configuration = config_services.create_configuration(
        testbed=testbed, user=users["manager"], modulation="sin", nodes=nodes[1:2], frequency_hz=100, amplitude_pct=75
    )
    return {"config": configuration.pk}


@pytest.mark.parametrize(("method", "path", "body", "role", "expected"), _cases())
def test_every_endpoint_answers_every_role_as_its_rights_say(
    world, users, client_for, method, path, body, role, expected
):
    response = getattr(client_for(users[role]), method)(path.format(**world), body, format="json")
    assert response.status_code == expected, response.content


def test_an_outsider_sees_no_node_of_a_testbed_they_do_not_belong_to(world, users, client_for):
    response = client_for(users["outsider"]).get("/api/v1/nodes/")
    assert response.json()["count"] == 0
    assert Node.objects.count() == 3


def test_an_outsider_gets_404_not_403_when_changing_a_foreign_node(world, users, client_for):
    response = client_for(users["outsider"]).delete(f"/api/v1/nodes/{A}/")
    assert response.status_code == 404
    assert "70b3d57ed0000001" not in response.content.decode()
    assert Node.objects.filter(dev_eui=A).exists()


def test_a_member_of_another_testbed_cannot_create_a_node_in_this_one(world, users, client_for, other_testbed):
    Membership.objects.create(user=users["outsider"], testbed=other_testbed, role="manager")
    response = client_for(users["outsider"]).post("/api/v1/nodes/", _node_body(), format="json")
    assert response.status_code == 400 and "testbed" in response.json()
