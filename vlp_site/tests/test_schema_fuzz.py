"""Schemathesis over the whole OpenAPI schema: no generated request may cause a server error.

Bounded for CI (``SCHEMA_FUZZ_EXAMPLES`` examples per operation and caller, 15 by
default); each operation runs as a staff token and as a viewer's, against a testbed
with nodes, a robot and history, so requests reach past the 404s. Only "no 5xx" is
checked here: whether answers match the schema is another issue's work.
"""

import os

import pytest
import schemathesis
from django.contrib.auth import get_user_model
from django.core.wsgi import get_wsgi_application
from hypothesis import HealthCheck, settings
from rest_framework.authtoken.models import Token
from schemathesis.checks import not_a_server_error

from configs.services import create_configuration
from detection.models import Robot
from nodes.models import Membership, Node, Testbed

EXAMPLES = int(os.environ.get("SCHEMA_FUZZ_EXAMPLES", "15"))

schema = schemathesis.openapi.from_wsgi("/api/schema/", get_wsgi_application())


@pytest.fixture(params=["staff", "viewer"])
def token(request, transactional_db, settings, tmp_path):
    settings.MEDIA_ROOT = tmp_path / "media"
    settings.ROBOT_ALLOWED_ORIGINS = ["http://127.0.0.1:9"]  # allowed, and nothing listens there
    settings.NETWORK_SERVER = "virtual"
    users = get_user_model().objects
    testbed = Testbed.objects.create(name="Lab A", slug="lab-a", application_id="app-a")
    nodes = [
        Node.objects.create(testbed=testbed, name=f"node-{i}", dev_eui=f"70b3d57ed00000{i:02x}", x=i, y=0.0)
        for i in range(1, 4)
    ]
    staff = users.create_user("staff", password="pw-staff-123", is_staff=True)
    viewer = users.create_user("viewer", password="pw-viewer-123")
    Membership.objects.create(user=viewer, testbed=testbed, role="viewer")
    Membership.objects.create(user=staff, testbed=testbed, role="manager")
    create_configuration(
        testbed=testbed, user=staff, modulation="pwm", nodes=nodes, frequency_hz=500, duty_cycle_pct=20,
        step={"frequency_hz": 100},
    )
    Robot.objects.create(testbed=testbed, base_url="http://127.0.0.1:9", height_m=1.2)
    user = staff if request.param == "staff" else viewer
    return Token.objects.create(user=user).key


@schema.parametrize()
@settings(
    max_examples=EXAMPLES,
    deadline=None,
    derandomize=True,
    suppress_health_check=list(HealthCheck),
)
def test_no_request_causes_a_server_error(case, token):
    case.call_and_validate(headers={"Authorization": f"Token {token}"}, checks=[not_a_server_error])
