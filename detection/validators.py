"""Django validators of the detection app's inputs."""

from django.conf import settings
from django.core.exceptions import ValidationError

from detection.robot_client import robot_url_problem


def validate_robot_url(value: str) -> None:
    problem = robot_url_problem(value, settings.ROBOT_ALLOWED_ORIGINS)
    if problem:
        raise ValidationError(f"Not a usable robot address: {problem}.", code="robot_url_not_allowed")
