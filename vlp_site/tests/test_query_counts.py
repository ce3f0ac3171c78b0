"""Queries per request of the main API endpoints, pinned, and the same for 3 rows as for 30.

Each endpoint is requested as a real client would: a member (operator) of the
testbed with ``Authorization: Token``. The expected counts are in
``query_counts.json`` beside this file; a change that adds a query to an endpoint
must change that file too, and a count that grows with the number of rows (an
N+1) fails whatever the file says. ``VLP_QUERY_COUNTS_SHOW=1`` prints what was
measured, for updating the file.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
from django.contrib.auth import get_user_model
from django.db import connection
from django.test.utils import CaptureQueriesContext
from rest_framework.authtoken.models import Token
from rest_framework.test import APIClient

from configs.services import create_configuration
from detection.models import Capture
from nodes.choices import Role
from nodes.models import Membership, Node, Testbed
from vlp_site.trace.services import emit

# By database vendor: PostgreSQL's configuration POST also takes the testbed's row lock.
EXPECTED_BY_VENDOR = json.loads((Path(__file__).with_name("query_counts.json")).read_text())
ENDPOINTS = (
    "testbeds-list",
    "testbeds-detail",
    "members-list",
    "members-detail",
    "nodes-list",
    "nodes-detail",
    "node-configurations",
    "configurations-list",
    "configurations-detail",
    "configurations-create",
    "configurations-preview",
    "trace-list",
    "lights",
    "captures-list",
)
SMALL, LARGE = 3, 30


class World:
    """A testbed whose every kind of row can be grown to ``n``: nodes, members, configurations
    (each on node 0 and one other node, so node 0's history grows too), trace events,
    captures, and testbeds the user is a member of."""

    def __init__(self):
        self.testbed = Testbed.objects.create(name="Lab A", slug="lab-a", application_id="app-a")
        users = get_user_model().objects
        self.user = users.create_user("operator", password="pw")
        Membership.objects.create(user=self.user, testbed=self.testbed, role=Role.OPERATOR)
        self.token = Token.objects.create(user=self.user)
        self.nodes: list[Node] = []
        self.counts = dict.fromkeys(("nodes", "members", "configurations", "events", "captures", "testbeds"), 0)

    def grow(self, n: int) -> None:
        while len(self.nodes) < n + 1:
            i = len(self.nodes)
            self.nodes.append(
                Node.objects.create(testbed=self.testbed, name=f"node-{i:03}", dev_eui=f"70b3d57ed000{i:04x}", x=i)
            )
        for i in range(self.counts["members"], n):
            member = get_user_model().objects.create_user(f"member-{i:03}")
            Membership.objects.create(user=member, testbed=self.testbed, role=Role.VIEWER)
        for i in range(self.counts["configurations"], n):
            create_configuration(
                testbed=self.testbed,
                user=self.user,
                modulation="pwm",
                nodes=[self.nodes[0], self.nodes[i + 1]],
                frequency_hz=200 + 10 * i,
                duty_cycle_pct=50,
                allow_duplicates=True,
            )
        for i in range(self.counts["events"], n):
            emit(self.testbed, "test.event", f"event {i}", actor=self.user)
        for i in range(self.counts["captures"], n):
            Capture.objects.create(testbed=self.testbed, source="upload", created_by=self.user, camera={"i": i})
        for i in range(self.counts["testbeds"], n):
            other = Testbed.objects.create(name=f"Lab {i:03}", slug=f"lab-{i:03}")
            Membership.objects.create(user=self.user, testbed=other, role=Role.VIEWER)
        self.counts = dict.fromkeys(self.counts, n)

    def client(self) -> APIClient:
        client = APIClient()
        client.credentials(HTTP_AUTHORIZATION=f"Token {self.token.key}")
        return client


def _requests(world: World, n: int):
    """Each endpoint's request: (name, method, path, body, expected status)."""
    node = world.nodes[0].dev_eui
    configuration = world.testbed.configurations.order_by("pk").first().pk
    body = {
        "testbed": "lab-a",
        "modulation": "pwm",
        # As many nodes as rows: the POST's queries must not grow with its node count either.
        "nodes": [n.dev_eui for n in world.nodes[1 : n + 1]],
        "frequency_hz": 20_000 + 500 * n,
        "duty_cycle_pct": 30,
        "step": {"frequency_hz": 1},
    }
    return {
        "testbeds-list": ("get", "/api/v1/testbeds/", None, 200),
        "testbeds-detail": ("get", "/api/v1/testbeds/lab-a/", None, 200),
        "members-list": ("get", "/api/v1/testbeds/lab-a/members/", None, 200),
        "members-detail": ("get", "/api/v1/testbeds/lab-a/members/member-000/", None, 200),
        "nodes-list": ("get", "/api/v1/nodes/", None, 200),
        "nodes-detail": ("get", f"/api/v1/nodes/{node}/", None, 200),
        "node-configurations": ("get", f"/api/v1/nodes/{node}/configurations/", None, 200),
        "configurations-list": ("get", "/api/v1/configurations/", None, 200),
        "configurations-detail": ("get", f"/api/v1/configurations/{configuration}/", None, 200),
        "configurations-create": ("post", "/api/v1/configurations/", body, 201),
        "configurations-preview": ("post", "/api/v1/configurations/preview/", body, 200),
        "trace-list": ("get", "/api/v1/trace/", None, 200),
        "lights": ("get", "/api/v1/testbeds/lab-a/lights/", None, 200),
        "captures-list": ("get", "/api/v1/testbeds/lab-a/captures/", None, 200),
    }


def _count(world: World, endpoint: str, n: int) -> tuple[int, dict]:
    world.grow(n)
    method, path, body, status = _requests(world, n)[endpoint]
    client = world.client()
    with CaptureQueriesContext(connection) as queries:
        response = getattr(client, method)(path, body, format="json") if body else getattr(client, method)(path)
    assert response.status_code == status, response.content[:500]
    return len(queries), response.json()


def _rows(payload) -> int:
    if isinstance(payload, dict) and "results" in payload:
        return len(payload["results"])
    if isinstance(payload, dict) and "node_configurations" in payload:
        return len(payload["node_configurations"])
    if isinstance(payload, dict) and "lights" in payload:
        return len(payload["lights"])
    return 1


@pytest.mark.parametrize("endpoint", ENDPOINTS)
def test_the_queries_of_an_endpoint_are_pinned_and_do_not_grow_with_its_rows(db, endpoint):
    expected = EXPECTED_BY_VENDOR[connection.vendor][endpoint]
    world = World()
    small, small_payload = _count(world, endpoint, SMALL)
    large, large_payload = _count(world, endpoint, LARGE)
    if os.environ.get("VLP_QUERY_COUNTS_SHOW"):
        print(f"\n{endpoint}: {small} queries with {SMALL} rows, {large} with {LARGE}")
    # The rows were really there: a list shows more of them, so the equal count means something.
    if endpoint.endswith(("-list", "node-configurations", "lights", "configurations-create", "-preview")):
        assert _rows(large_payload) > _rows(small_payload), endpoint
    assert large == small, f"{endpoint}: {small} queries with {SMALL} rows but {large} with {LARGE} (an N+1)"
    assert small == expected, f"{endpoint}: {small} queries on {connection.vendor}, query_counts.json says {expected}"


def test_every_endpoint_is_pinned_for_every_database(db):
    world = World()
    world.grow(1)
    assert set(_requests(world, 1)) == set(ENDPOINTS)
    for vendor in ("sqlite", "postgresql"):
        assert set(EXPECTED_BY_VENDOR[vendor]) == set(ENDPOINTS), vendor


def test_a_configuration_post_inserts_each_kind_of_row_in_one_statement_in_order(db):
    world = World()
    world.grow(LARGE)
    _, _, body, _ = _requests(world, LARGE)["configurations-create"]
    with CaptureQueriesContext(connection) as queries:
        response = world.client().post("/api/v1/configurations/", body, format="json")
    assert response.status_code == 201
    inserts = [query["sql"].split("(", 1)[0].split()[-1].strip('"') for query in queries if "INSERT" in query["sql"]]
    assert sorted(inserts) == ["configs_configuration", "configs_nodeconfiguration", "trace_traceevent"]
    rows = response.json()["node_configurations"]
    assert [row["position"] for row in rows] == list(range(LARGE))
    assert [row["id"] for row in rows] == sorted(row["id"] for row in rows)  # keys returned, in order
    assert [row["dev_eui"] for row in rows] == body["nodes"]
