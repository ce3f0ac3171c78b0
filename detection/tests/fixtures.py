"""Fixtures of the capture tests, shared with the portal's Detection page tests: a Celery that
runs tasks in-process, a media folder of the test's own, the virtual robot's scene as inventory."""

import pytest

from configs.choices import State
from configs.services import create_configuration
from nodes.models import Node
from simulator.robot.scene import default_scene
from vlp_site import celery_app

__all__ = ["eager_celery", "media", "scene_testbed"]


@pytest.fixture
def eager_celery():
    # The task runs in-process when the transaction commits, as a worker would run it.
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
