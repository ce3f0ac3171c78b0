"""The detection app's signals: how its services hand work to Celery without importing the tasks.

``detection.services`` sends these once the transaction that saved the rows has
committed; ``DetectionConfig.ready`` (``detection/apps.py``) connects the
receivers that enqueue the matching Celery task of ``detection.tasks``, so every
process that loads the app has them. The dependency is one-way: the tasks import the services, never the
other way round (``docs/architecture.md``, "Layering").
"""

from django.dispatch import Signal

#: A capture was saved as pending; ``capture_id`` names it. Its receiver runs
#: :func:`detection.services.run_capture` in a worker.
capture_pending = Signal()

#: A robot's periodic fetching (re)started; ``robot_id`` and ``generation`` name the
#: chain. Its receiver starts the chain of :func:`detection.services.periodic_tick`.
periodic_fetch_started = Signal()
