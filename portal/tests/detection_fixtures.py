"""Fixtures of the Detection page's tests: the virtual robot's scene as inventory, the robot serving it."""

import pytest

from configs.choices import State
from configs.services import create_configuration
from detection.models import Robot
from nodes.models import Node
from simulator.robot.scene import default_scene
from simulator.robot.server import start_robot_server
from vlp_site import celery_app

__all__ = ["eager_celery", "media", "scene_testbed", "robot_server", "robot"]


@pytest.fixture
def eager_celery():
    # The capture task runs in-process once the request's writes commit, as a worker would run it.
    previous = celery_app.conf.task_always_eager
    celery_app.conf.task_always_eager = True
    yield
    celery_app.conf.task_always_eager = previous


@pytest.fixture
def media(settings, tmp_path):
    settings.MEDIA_ROOT = tmp_path / "media"


@pytest.fixture
def scene_testbed(testbed, users):
    """The virtual robot's scene as inventory: same names, positions and applied lights."""
    scene = default_scene()
    for i, light in enumerate(scene.nodes):
        node = Node.objects.create(testbed=testbed, name=light.name, dev_eui=f"{i + 1:016x}", x=light.x, y=light.y)
        configuration = create_configuration(
            testbed=testbed,
            user=users["operator"],
            modulation="pwm",
            nodes=[node],
            frequency_hz=int(light.frequency_hz),
            duty_cycle_pct=round(light.duty_cycle * 100),
        )
        configuration.node_configurations.update(state=State.APPLIED)
    return scene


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
