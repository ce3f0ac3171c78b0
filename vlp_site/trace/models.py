"""The persisted system trace."""

from django.conf import settings
from django.db import models
from django.db.models import Q

from vlp_site.trace.choices import Level


class TraceEvent(models.Model):
    """Something that happened in a testbed, in the words a person reads in the trace.

    ``kind`` is a dotted machine name (``node.created``, ``configuration.queued``)
    for filtering; ``data`` carries the structured details; ``actor`` is the user
    who caused it, or empty for the system (worker, listener).
    """

    testbed = models.ForeignKey("nodes.Testbed", on_delete=models.CASCADE, related_name="trace_events")
    time = models.DateTimeField(auto_now_add=True, db_index=True)
    level = models.CharField(max_length=10, choices=Level.choices, default=Level.INFO)
    kind = models.CharField(max_length=64)
    message = models.TextField()
    data = models.JSONField(default=dict, blank=True)
    actor = models.ForeignKey(
        settings.AUTH_USER_MODEL, on_delete=models.SET_NULL, null=True, blank=True, related_name="+"
    )

    class Meta:
        ordering = ["-time", "-pk"]
        indexes = [models.Index(fields=["testbed", "-time", "-id"], name="trace_testbed_newest_first")]
        constraints = [models.CheckConstraint(condition=Q(level__in=Level.values), name="trace_level_valid")]

    def __str__(self) -> str:
        return f"[{self.level}] {self.kind}: {self.message}"
