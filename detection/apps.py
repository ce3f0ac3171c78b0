"""Django app configuration for the detection library."""

from django.apps import AppConfig


class DetectionConfig(AppConfig):
    """The frame pipeline app: detectors, fingerprints, identification, localisation."""

    name = "detection"
    verbose_name = "Node detection"
    default_auto_field = "django.db.models.BigAutoField"

    def ready(self):
        # The wiring of the app: detection.services sends detection.signals, and these
        # receivers enqueue the Celery tasks of detection.tasks, which import the
        # services (never the reverse). The tasks module (NumPy, OpenCV, numba) is
        # imported on the first send, not by every manage.py command.
        from detection.signals import capture_pending, periodic_fetch_started

        capture_pending.connect(_enqueue_capture, dispatch_uid="detection.enqueue_capture")
        periodic_fetch_started.connect(_enqueue_periodic_fetch, dispatch_uid="detection.enqueue_periodic_fetch")


def _enqueue_capture(*, capture_id: int, **_kwargs) -> None:
    from detection.tasks import run_capture_task

    run_capture_task.delay(capture_id)


def _enqueue_periodic_fetch(*, robot_id: int, generation: int, **_kwargs) -> None:
    from detection.tasks import periodic_fetch_task

    periodic_fetch_task.delay(robot_id, generation)
