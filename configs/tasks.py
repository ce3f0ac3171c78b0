"""Celery tasks of the configs app: thin wrappers that call ``configs.delivery``."""

from __future__ import annotations

import datetime as dt
import logging
from collections.abc import Iterable

from celery import shared_task
from django.utils import timezone

from configs import delivery

logger = logging.getLogger("vlp.delivery")

# An ETA closer than this is sent without one: the worker runs it at once.
_IMMEDIATE = dt.timedelta(milliseconds=5)


@shared_task(name="configs.deliver", ignore_result=True, bind=True)
def deliver(self, node_configuration_id: int) -> str:
    """Publish one node configuration's downlink at its slot; idempotent.

    A run for a row that is no longer queued does nothing; a run that comes early
    (a redelivered task) or finds the broker away schedules itself for the row's
    (new) expected send time.
    """
    attempt = delivery.publish(node_configuration_id)
    # An eager run (tests, task_always_eager) would run the retry at once and recurse;
    # the row keeps its next attempt time and the listener's sweep enqueues it.
    if attempt.retry_at is not None and not self.request.is_eager:
        _send(deliver, node_configuration_id, attempt.retry_at)
    return attempt.outcome


def _send(task, pk: int, at: dt.datetime | None, producer=None) -> None:
    if at is not None and at - timezone.now() > _IMMEDIATE:
        task.apply_async((pk,), eta=at, producer=producer)
    else:
        task.apply_async((pk,), producer=producer)


# Up to this many rows the request enqueues their tasks itself; a larger
# configuration hands the list to one fan-out task, so the API does not wait for
# hundreds of broker round trips (about 0.4 ms each).
FAN_OUT_ABOVE = 8


def enqueue(rows: Iterable[tuple[int, dt.datetime | None]]) -> int:
    """One delivery task per ``(node configuration id, expected send time)``; returns how many
    were handed on (directly, or to the fan-out task).

    Runs after the commit that saved the rows. If the Celery broker is down, or a
    worker dies with the fan-out task, the rows stay queued with their send times,
    and the listener's sweep enqueues them later.
    """
    rows = list(rows)
    if len(rows) > FAN_OUT_ABOVE:
        try:
            fan_out.apply_async(([(pk, at.isoformat() if at else None) for pk, at in rows],))
            return len(rows)
        except Exception:
            logger.exception("could not enqueue the fan-out task; the listener's sweep will enqueue the rows")
            return 0
    return _enqueue_each(rows)


@shared_task(name="configs.fan_out", ignore_result=True)
def fan_out(rows: list[tuple[int, str | None]]) -> int:
    """Enqueue the delivery tasks of a large configuration, from a worker."""
    return _enqueue_each([(pk, dt.datetime.fromisoformat(at) if at else None) for pk, at in rows])


def _enqueue_each(rows: list[tuple[int, dt.datetime | None]]) -> int:
    sent = 0
    try:
        with deliver.app.producer_or_acquire() as producer:
            for pk, at in rows:
                _send(deliver, pk, at, producer)
                sent += 1
    except Exception:
        logger.exception("could not enqueue delivery tasks; the listener's sweep will enqueue the rest")
    return sent
