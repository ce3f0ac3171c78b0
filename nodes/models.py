"""The node inventory: testbeds, who may use them, and their nodes."""

from django.conf import settings
from django.core.exceptions import ValidationError
from django.core.validators import MaxValueValidator, MinValueValidator
from django.db import models
from django.db.models import Q

from nodes.choices import Region, Role
from nodes.eui import validate_stored_eui
from nodes.fields import EUIField
from nodes.network_servers.ids import validate_application_id
from vlp_site.validators import validate_finite

# A node's ceiling coordinates lie within this distance of the testbed's origin (m): any
# room fits; infinity and NaN (which would break every list that shows them) do not.
COORDINATE_LIMIT_M = 10_000.0
APPLICATION_ID_IN_USE = "Another testbed has this application already."
_COORDINATE_VALIDATORS = [
    validate_finite,
    MinValueValidator(-COORDINATE_LIMIT_M),
    MaxValueValidator(COORDINATE_LIMIT_M),
]


def _coordinate_in_range(name: str) -> Q:
    # NaN compares greater than every number in PostgreSQL, so the upper bound refuses it too.
    in_range = Q(**{f"{name}__gte": -COORDINATE_LIMIT_M, f"{name}__lte": COORDINATE_LIMIT_M})
    return Q(**{f"{name}__isnull": True}) | in_range


class Testbed(models.Model):
    """One lab installation: a ceiling of nodes behind one LoRaWAN application."""

    name = models.CharField(max_length=100, unique=True)
    slug = models.SlugField(max_length=50, unique=True)
    description = models.TextField(blank=True)
    application_id = models.CharField(
        "network-server application id",
        max_length=100,
        blank=True,
        validators=[validate_application_id],
        help_text="ChirpStack application UUID or The Things Stack application id@tenant; "
        "one testbed per application. Only staff set it.",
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
            # One testbed per application: another's would give its traffic, lights and reports away.
            models.UniqueConstraint(
                fields=["application_id"], condition=~Q(application_id=""), name="testbed_application_id_unique"
            ),
            # No MQTT topic separator or wildcard can reach a subscription (the id is a topic level).
            models.CheckConstraint(
                condition=Q(application_id="") | Q(application_id__regex=r"^[A-Za-z0-9][A-Za-z0-9._@-]*$"),
                name="testbed_application_id_one_topic_level",
            ),
        ]

    def __str__(self) -> str:
        return self.name

    def clean(self):
        super().clean()
        if self.application_id and self.application_id_in_use(self.application_id, exclude_pk=self.pk):
            raise ValidationError({"application_id": [APPLICATION_ID_IN_USE]})

    @classmethod
    def application_id_in_use(cls, application_id: str, *, exclude_pk=None) -> bool:
        """Whether another testbed has this application — by its id, or by its slug where the
        virtual network server takes the slug for a missing id."""
        others = cls.objects.exclude(pk=exclude_pk) if exclude_pk else cls.objects.all()
        return others.filter(Q(application_id=application_id) | Q(application_id="", slug=application_id)).exists()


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
    ``configs.NodeConfiguration``. Deleting a node retires it (``retired_at``): it
    leaves the network server and every list, and keeps its history; only a purge
    erases it.
    """

    testbed = models.ForeignKey(Testbed, on_delete=models.PROTECT, related_name="nodes")
    name = models.CharField(max_length=100)
    dev_eui = EUIField("DevEUI", unique=True, validators=[validate_stored_eui])
    join_eui = EUIField("JoinEUI", blank=True, validators=[validate_stored_eui])
    description = models.TextField(blank=True)
    x = models.FloatField("ceiling x (m)", null=True, blank=True, validators=_COORDINATE_VALIDATORS)
    y = models.FloatField("ceiling y (m)", null=True, blank=True, validators=_COORDINATE_VALIDATORS)
    z = models.FloatField("ceiling z (m)", null=True, blank=True, validators=_COORDINATE_VALIDATORS)
    enabled = models.BooleanField(default=True)
    created_by = models.ForeignKey(
        settings.AUTH_USER_MODEL, on_delete=models.SET_NULL, null=True, blank=True, related_name="+"
    )
    created_at = models.DateTimeField(auto_now_add=True)
    last_seen_at = models.DateTimeField(null=True, blank=True)
    battery_mv = models.PositiveIntegerField("battery (mV)", null=True, blank=True)
    temperature_c = models.FloatField("temperature (°C)", null=True, blank=True, validators=[validate_finite])
    retired_at = models.DateTimeField(
        null=True,
        blank=True,
        help_text="When the node was taken out of service; a retired node keeps its history.",
    )

    class Meta:
        ordering = ["testbed", "name", "pk"]
        constraints = [
            models.UniqueConstraint(fields=["testbed", "name"], name="node_name_unique_per_testbed"),
            models.CheckConstraint(condition=Q(dev_eui__regex=r"^[0-9a-f]{16}$"), name="node_dev_eui_normalised"),
            models.CheckConstraint(
                condition=Q(join_eui="") | Q(join_eui__regex=r"^[0-9a-f]{16}$"), name="node_join_eui_normalised"
            ),
            models.CheckConstraint(condition=_coordinate_in_range("x"), name="node_x_finite_in_range"),
            models.CheckConstraint(condition=_coordinate_in_range("y"), name="node_y_finite_in_range"),
            models.CheckConstraint(condition=_coordinate_in_range("z"), name="node_z_finite_in_range"),
        ]

    def __str__(self) -> str:
        return f"{self.name} ({self.dev_eui})"
