"""Celery tasks of the detection app: thin, by primary key, idempotent.

They call ``detection.services``; the services reach them only through
``detection.signals``, whose receivers (``detection/apps.py``) enqueue them, so
the imports run one way: tasks → services.
"""

import threading

from celery import shared_task
from celery.signals import worker_ready

from detection import services
from detection.pipeline import warm_up_kernels


@worker_ready.connect
def warm_up_detection(**_kwargs) -> threading.Thread:
    """Compile (or load) the detector's kernels in the background as the worker
    starts: on a fresh checkout that takes half a minute, which the first capture
    would otherwise wait for."""
    thread = threading.Thread(target=warm_up_kernels, name="detection-warm-up", daemon=True)
    thread.start()
    return thread


@shared_task(ignore_result=True)
def run_capture_task(capture_id: int) -> None:
    services.run_capture(capture_id)


@shared_task(ignore_result=True)
def periodic_fetch_task(robot_id: int, generation: int) -> None:
    delay = services.periodic_tick(robot_id, generation)
    if delay is not None:
        periodic_fetch_task.apply_async((robot_id, generation), countdown=delay)
