from django.db import models


class Level(models.TextChoices):
    """Severity of a trace event, as a person reading the trace weighs it."""

    DEBUG = "debug", "Debug"
    INFO = "info", "Info"
    WARNING = "warning", "Warning"
    ERROR = "error", "Error"
