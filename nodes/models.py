"""The node inventory: testbeds, who may use them, and their nodes."""

from django.conf import settings
from django.core.validators import MaxValueValidator, MinValueValidator
from django.db import models
from django.db.models import Q

from nodes.choices import Region, Role
from nodes.eui import validate_stored_eui
from nodes.fields import EUIField


class Testbed(models.Model):
    """One lab installation: a ceiling of nodes behind one LoRaWAN application."""

    name = models.CharField(max_length=100, unique=True)
    slug = models.SlugField(max_length=50, unique=True)
    description = models.TextField(blank=True)
    application_id = models.CharField(
        "network-server application id",
        max_length=100,
        blank=True,
        help_text="ChirpStack application UUID or The Things Stack application id@tenant.",
    )
    downlink_fport = models.PositiveSmallIntegerField(
        "downlink fPort", default=10, validators=[MinValueValidator(1), MaxValueValidator(223)]
    )
    region = models.CharField(max_length=8, choices=Region.choices, default=Region.EU868)
    rx2_data_rate = models.PositiveSmallIntegerField(
        "RX2 data rate", default=0, validators=[MaxValueValidator(15)], help_text="Class C downlinks use RX2."
    )
    created_at = models.DateTimeField(auto_now_add=True)

    class Meta:
        ordering = ["name", "pk"]
        constraints = [
            models.CheckConstraint(
                condition=Q(downlink_fport__gte=1, downlink_fport__lte=223), name="testbed_fport_in_lorawan_range"
            ),
            models.CheckConstraint(condition=Q(rx2_data_rate__lte=15), name="testbed_rx2_data_rate_in_range"),
        ]

    def __str__(self) -> str:
        return self.name


class Membership(models.Model):
    """A user's role in one testbed."""

    user = models.ForeignKey(settings.AUTH_USER_MODEL, on_delete=models.CASCADE, related_name="memberships")
    testbed = models.ForeignKey(Testbed, on_delete=models.CASCADE, related_name="memberships")
    role = models.CharField(max_length=10, choices=Role.choices, default=Role.VIEWER)
    created_at = models.DateTimeField(auto_now_add=True)

    class Meta:
        ordering = ["testbed", "user__username", "pk"]
        constraints = [
            models.UniqueConstraint(fields=["user", "testbed"], name="membership_unique_per_user_and_testbed"),
            models.CheckConstraint(condition=Q(role__in=Role.values), name="membership_role_valid"),
        ]

    def __str__(self) -> str:
        return f"{self.user} — {self.role} of {self.testbed}"


class Node(models.Model):
    """A LED luminaire with its LoRaWAN end device (B-L072Z-LRWAN1 and light driver).

    ``last_seen_at``, ``battery_mv`` and ``temperature_c`` are filled from the
    node's alive uplinks; the node's current light is its latest applied
    ``configs.NodeConfiguration``.
    """

    testbed = models.ForeignKey(Testbed, on_delete=models.PROTECT, related_name="nodes")
    name = models.CharField(max_length=100)
    dev_eui = EUIField("DevEUI", unique=True, validators=[validate_stored_eui])
    join_eui = EUIField("JoinEUI", blank=True, validators=[validate_stored_eui])
    description = models.TextField(blank=True)
    x = models.FloatField("ceiling x (m)", null=True, blank=True)
    y = models.FloatField("ceiling y (m)", null=True, blank=True)
    z = models.FloatField("ceiling z (m)", null=True, blank=True)
    enabled = models.BooleanField(default=True)
    created_by = models.ForeignKey(
        settings.AUTH_USER_MODEL, on_delete=models.SET_NULL, null=True, blank=True, related_name="+"
    )
    created_at = models.DateTimeField(auto_now_add=True)
    last_seen_at = models.DateTimeField(null=True, blank=True)
    battery_mv = models.PositiveIntegerField("battery (mV)", null=True, blank=True)
    temperature_c = models.FloatField("temperature (°C)", null=True, blank=True)

    class Meta:
        ordering = ["testbed", "name", "pk"]
        constraints = [
            models.UniqueConstraint(fields=["testbed", "name"], name="node_name_unique_per_testbed"),
            models.CheckConstraint(condition=Q(dev_eui__regex=r"^[0-9a-f]{16}$"), name="node_dev_eui_normalised"),
            models.CheckConstraint(
                condition=Q(join_eui="") | Q(join_eui__regex=r"^[0-9a-f]{16}$"), name="node_join_eui_normalised"
            ),
        ]

    def __str__(self) -> str:
        return f"{self.name} ({self.dev_eui})"
