"""Django app configuration for the detection library."""

from django.apps import AppConfig


class DetectionConfig(AppConfig):
    """The frame pipeline app: detectors, fingerprints, identification, localisation."""

    name = "detection"
    verbose_name = "Node detection"
    default_auto_field = "django.db.models.BigAutoField"
