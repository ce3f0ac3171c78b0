"""Celery tasks of the detection app: thin, by primary key, idempotent."""

from celery import shared_task

from detection import services


@shared_task(ignore_result=True)
def run_capture_task(capture_id: int) -> None:
    services.run_capture(capture_id)


@shared_task(ignore_result=True)
def periodic_fetch_task(robot_id: int, generation: int) -> None:
    delay = services.periodic_tick(robot_id, generation)
    if delay is not None:
        periodic_fetch_task.apply_async((robot_id, generation), countdown=delay)
