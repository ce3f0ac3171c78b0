"""Robot camera frames and what the pipeline found in them."""

from django.conf import settings
from django.core.validators import MaxValueValidator, MinValueValidator
from django.db import models
from django.db.models import Q

from detection import limits
from detection.choices import CaptureSource, CaptureState
from detection.validators import validate_robot_url
from vlp_site.validators import validate_finite


class Robot(models.Model):
    """A testbed's robot: where to reach it and how its camera sees the ceiling.

    ``height_m`` is the ceiling's height above the lens — the testbed's geometry,
    not something the robot's headers tell. Periodic fetching re-schedules
    itself while ``fetch_period_s`` is set; ``fetch_generation`` changes on every
    start and stop, so a task of an earlier run knows to end.
    """

    testbed = models.OneToOneField("nodes.Testbed", on_delete=models.CASCADE, related_name="robot")
    base_url = models.URLField(
        "robot address",
        validators=[validate_robot_url],
        help_text="e.g. http://192.168.1.50:8081; its origin must be one of ROBOT_ALLOWED_ORIGINS.",
    )
    height_m = models.FloatField(
        "ceiling height above the lens (m)",
        default=1.5,
        validators=[validate_finite, MinValueValidator(0.1), MaxValueValidator(20)],
    )
    fetch_period_s = models.FloatField(
        "periodic fetch period (s)",
        null=True,
        blank=True,
        validators=[validate_finite, MinValueValidator(limits.PERIOD_MIN_S), MaxValueValidator(limits.PERIOD_MAX_S)],
        help_text="Empty: no periodic fetching.",
    )
    fetch_generation = models.PositiveIntegerField(default=0, editable=False)
    last_fetch_at = models.DateTimeField(null=True, blank=True)
    last_error = models.TextField(blank=True)

    class Meta:
        ordering = ["testbed", "pk"]
        constraints = [
            # The upper bound refuses NaN in PostgreSQL, where NaN compares above every number.
            models.CheckConstraint(condition=Q(height_m__gt=0, height_m__lte=20), name="robot_height_in_range"),
            models.CheckConstraint(
                condition=Q(fetch_period_s__isnull=True)
                | Q(fetch_period_s__gte=limits.PERIOD_MIN_S, fetch_period_s__lte=limits.PERIOD_MAX_S),
                name="robot_period_at_least_half_a_second",
            ),
        ]

    def __str__(self) -> str:
        return f"robot of {self.testbed} at {self.base_url}"


class Capture(models.Model):
    """One camera frame of a testbed and the detection result for it.

    ``camera`` holds the figures the pipeline used (focal length, principal
    point, row time, exposure, ceiling height); ``result`` is the JSON of
    ``manage.py detect`` for the frame; ``annotated`` shows it drawn on the frame.
    """

    testbed = models.ForeignKey("nodes.Testbed", on_delete=models.CASCADE, related_name="captures")
    source = models.CharField(max_length=10, choices=CaptureSource.choices)
    created_by = models.ForeignKey(
        settings.AUTH_USER_MODEL, on_delete=models.SET_NULL, null=True, blank=True, related_name="+"
    )
    created_at = models.DateTimeField(auto_now_add=True, db_index=True)
    frame = models.FileField(upload_to="captures/%Y/%m/%d/", blank=True)
    annotated = models.FileField(upload_to="captures/%Y/%m/%d/", blank=True)
    camera = models.JSONField(default=dict, blank=True)
    detector = models.CharField(max_length=32, blank=True)
    state = models.CharField(max_length=10, choices=CaptureState.choices, default=CaptureState.PENDING)
    reason = models.TextField(blank=True)
    result = models.JSONField(null=True, blank=True)
    elapsed_ms = models.FloatField(null=True, blank=True, help_text="Pipeline time for the frame, decoding excluded.")
    finished_at = models.DateTimeField(null=True, blank=True)

    class Meta:
        ordering = ["-created_at", "-pk"]
        constraints = [
            models.CheckConstraint(condition=Q(state__in=CaptureState.values), name="capture_state_valid"),
            models.CheckConstraint(condition=Q(source__in=CaptureSource.values), name="capture_source_valid"),
            models.CheckConstraint(
                condition=~Q(state=CaptureState.FAILED) | ~Q(reason=""), name="capture_failed_has_reason"
            ),
        ]

    def __str__(self) -> str:
        return f"capture #{self.pk} of {self.testbed} [{self.state}]"
