"""Light configurations and their history, one row per request and per node."""

import uuid

from django.conf import settings
from django.db import models
from django.db.models import Q

from configs import codec
from configs.choices import Modulation, State


class Configuration(models.Model):
    """One user's request to light one node or an ordered list of nodes.

    Node *i* of ``node_order`` gets the base parameters plus *i* × ``step``; the
    resolved parameters of each node are its ``NodeConfiguration``.
    """

    testbed = models.ForeignKey("nodes.Testbed", on_delete=models.CASCADE, related_name="configurations")
    created_by = models.ForeignKey(
        settings.AUTH_USER_MODEL, on_delete=models.SET_NULL, null=True, blank=True, related_name="+"
    )
    created_at = models.DateTimeField(auto_now_add=True, db_index=True)
    modulation = models.CharField(max_length=3, choices=Modulation.choices)
    frequency_hz = models.PositiveIntegerField(null=True, blank=True)
    duty_cycle_pct = models.PositiveSmallIntegerField(null=True, blank=True)
    amplitude_pct = models.PositiveSmallIntegerField(null=True, blank=True)
    phase_deg = models.PositiveSmallIntegerField(null=True, blank=True)
    step = models.JSONField(default=dict, blank=True, help_text="Per-parameter increment from one node to the next.")
    node_order = models.JSONField(default=list, help_text="DevEUIs in the order the step is applied.")
    allow_duplicates = models.BooleanField(default=False)
    note = models.TextField(blank=True)

    class Meta:
        ordering = ["-created_at", "-pk"]
        constraints = [
            models.CheckConstraint(condition=Q(modulation__in=Modulation.values), name="configuration_modulation_valid")
        ]

    def __str__(self) -> str:
        return f"{self.get_modulation_display()} configuration #{self.pk} of {self.testbed}"

    @property
    def node_rows(self):
        """Its node configurations: those ``create_configuration`` has just saved, in order
        (``saved_rows``, so the API answers a POST without reading them back), else the
        relation's (which the API's views prefetch in position order)."""
        saved = getattr(self, "saved_rows", None)
        return saved if saved is not None else self.node_configurations.all()


class NodeConfiguration(models.Model):
    """One node's share of a configuration, and its journey to the node.

    ``downlink_id`` is our id of the downlink; network servers echo it in their
    acknowledgements. ``achieved_frequency_mhz`` is what the node reported it
    generates. The state moves only forward, by conditional UPDATEs, each
    stamping its own time (one exception: a publish the broker never accepted
    puts the row back to queued, with the error in ``reason`` and a new
    ``expected_send_at`` for the next attempt; and a new ``downlink_id`` when the
    first may still reach the network server or its answer was lost with the
    listener's broker session, see ``configs.delivery``).

    ``expected_send_at`` is when the downlink is planned to leave for the network
    server, paced by the gateway's duty cycle (``configs.pacing``);
    ``airtime_ms`` is its time on air at the testbed's RX2 data rate;
    ``report_event_id`` is the network server's id of the uplink that reported
    the outcome, so a duplicate of that uplink changes nothing.
    """

    configuration = models.ForeignKey(Configuration, on_delete=models.CASCADE, related_name="node_configurations")
    # PROTECT: history goes only with an explicit purge of the node (nodes.services.purge_node).
    node = models.ForeignKey("nodes.Node", on_delete=models.PROTECT, related_name="configurations")
    position = models.PositiveIntegerField(help_text="Index of the node in the configuration's order.")
    modulation = models.CharField(max_length=3, choices=Modulation.choices)
    frequency_hz = models.PositiveIntegerField(null=True, blank=True)
    duty_cycle_pct = models.PositiveSmallIntegerField(null=True, blank=True)
    amplitude_pct = models.PositiveSmallIntegerField(null=True, blank=True)
    phase_deg = models.PositiveSmallIntegerField(null=True, blank=True)
    payload = models.BinaryField(max_length=242)
    downlink_id = models.UUIDField(default=uuid.uuid4, unique=True, editable=False)
    state = models.CharField(max_length=10, choices=State.choices, default=State.QUEUED, db_index=True)
    reason = models.TextField(blank=True)
    achieved_frequency_mhz = models.PositiveBigIntegerField(null=True, blank=True)
    queued_at = models.DateTimeField(auto_now_add=True)
    published_at = models.DateTimeField(null=True, blank=True)
    sent_at = models.DateTimeField(null=True, blank=True)
    applied_at = models.DateTimeField(null=True, blank=True)
    failed_at = models.DateTimeField(null=True, blank=True)
    expected_send_at = models.DateTimeField("expected send time", null=True, blank=True)
    airtime_ms = models.FloatField("time on air (ms)", null=True, blank=True)
    attempts = models.PositiveSmallIntegerField(default=0, help_text="Publish attempts the broker did not accept.")
    report_event_id = models.CharField(max_length=100, blank=True, default="")

    class Meta:
        ordering = ["-queued_at", "-pk"]
        # Serves "each node's newest row" (current and intended lights).
        indexes = [
            models.Index(fields=["node", "-queued_at", "-id"], name="nodeconfig_node_newest_first"),
            # Serves the fingerprint-clash check: the few rows at a requested frequency.
            models.Index(fields=["frequency_hz"], name="nodeconfig_frequency"),
            # Serves the pacing (a testbed's latest planned send) and the sweeps of overdue rows.
            models.Index(fields=["state", "expected_send_at"], name="nodeconfig_state_send_time"),
            models.Index(fields=["expected_send_at"], name="nodeconfig_send_time"),
        ]
        constraints = [
            models.UniqueConstraint(fields=["configuration", "node"], name="nodeconfig_one_per_node_and_configuration"),
            models.CheckConstraint(condition=Q(state__in=State.values), name="nodeconfig_state_valid"),
            models.CheckConstraint(condition=Q(modulation__in=Modulation.values), name="nodeconfig_modulation_valid"),
            models.CheckConstraint(
                condition=~Q(state=State.FAILED) | ~Q(reason=""), name="nodeconfig_failed_has_reason"
            ),
            models.UniqueConstraint(
                fields=["report_event_id"], condition=~Q(report_event_id=""), name="nodeconfig_report_event_once"
            ),
        ]

    def __str__(self) -> str:
        return f"{self.node} ← {self.describe_light()} [{self.state}]"

    @property
    def light(self) -> codec.LightConfig:
        """The resolved parameters as the codec's dataclass."""
        return light_from_parameters(
            self.modulation, self.frequency_hz, self.duty_cycle_pct, self.amplitude_pct, self.phase_deg
        )

    @property
    def next_attempt_at(self):
        """When a publish the broker refused is tried again (None unless one is pending)."""
        return self.expected_send_at if self.state == State.QUEUED and self.attempts else None

    @property
    def achieved_frequency_hz(self) -> float | None:
        return None if self.achieved_frequency_mhz is None else self.achieved_frequency_mhz / 1000

    def describe_light(self) -> str:
        return describe(self.light)


def light_from_parameters(modulation, frequency_hz, duty_cycle_pct, amplitude_pct, phase_deg) -> codec.LightConfig:
    if modulation == Modulation.PWM:
        return codec.PwmLight(frequency_hz, duty_cycle_pct)
    if modulation == Modulation.SIN:
        return codec.SineLight(frequency_hz, amplitude_pct, phase_deg if phase_deg is not None else 0)
    return codec.LightOff()


def describe(light: codec.LightConfig) -> str:
    """A light as a person reads it: ``PWM 200 Hz, 50 %``."""
    if isinstance(light, codec.PwmLight):
        return f"PWM {light.frequency_hz} Hz, {light.duty_cycle_pct} %"
    if isinstance(light, codec.SineLight):
        return f"sine {light.frequency_hz} Hz, {light.amplitude_pct} %, {light.phase_deg}°"
    return "off"
