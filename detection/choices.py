"""Enumerations of captures."""

from django.db import models


class CaptureSource(models.TextChoices):
    UPLOAD = "upload", "Uploaded frame"
    ROBOT = "robot", "Fetched from the robot"


class CaptureState(models.TextChoices):
    """pending (saved, waiting for a worker) → done, or failed with a reason."""

    PENDING = "pending", "Pending"
    DONE = "done", "Done"
    FAILED = "failed", "Failed"
