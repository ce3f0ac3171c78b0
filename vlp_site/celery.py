"""The Celery application of the platform (the ``worker`` process).

Settings come from Django's, prefixed ``CELERY_`` (see ``vlp_site/settings.py``):
Redis is broker and result backend when ``REDIS_URL`` is set. Start a worker with
``celery -A vlp_site worker`` (the Procfile's ``worker``).
"""

import os

from celery import Celery

os.environ.setdefault("DJANGO_SETTINGS_MODULE", "vlp_site.settings")

app = Celery("vlp_site")
app.config_from_object("django.conf:settings", namespace="CELERY")
app.autodiscover_tasks()
