"""The VLP platform's Django project package."""

# The Celery app is created with the project, so `@shared_task`s bind to it everywhere.
from vlp_site.celery import app as celery_app

__all__ = ["celery_app"]
