"""Fixtures of the Detection page's tests: the virtual robot's scene as inventory, the robot serving it."""

import pytest

from detection.models import Robot
from detection.tests import fixtures as capture_fixtures
from simulator.robot.server import start_robot_server

__all__ = ["eager_celery", "media", "scene_testbed", "robot_server", "robot"]

# The capture tests' own fixtures, passed on to the page's tests.
eager_celery = capture_fixtures.eager_celery
media = capture_fixtures.media
scene_testbed = capture_fixtures.scene_testbed


@pytest.fixture
def robot_server(scene_testbed, settings):
    """A virtual robot on a free port, allowed as a robot origin (not yet the testbed's robot)."""
    server, thread = start_robot_server(scene_testbed, seed=3)
    settings.ROBOT_ALLOWED_ORIGINS = [server.url]
    # A short exposure, so every node's stripes are resolved (500 µs washes out 2 kHz).
    server.robot.update_settings({"exposure_us": 60})
    yield server
    server.shutdown()
    server.server_close()
    thread.join(timeout=5)


@pytest.fixture
def robot(testbed, scene_testbed, robot_server):
    """The testbed's robot: the virtual one."""
    Robot.objects.create(testbed=testbed, base_url=robot_server.url, height_m=scene_testbed.height_m)
    return robot_server
