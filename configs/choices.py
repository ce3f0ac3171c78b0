"""Enumerations of light configurations."""

from django.db import models


class Modulation(models.TextChoices):
    """How a node drives its LED; the values are the codec's labels."""

    OFF = "off", "Off"
    PWM = "pwm", "PWM"
    SIN = "sin", "Sine"


class State(models.TextChoices):
    """Where one node's configuration is on its way to the node.

    queued → published (handed to the MQTT broker) → sent (the gateway
    transmitted it) → applied (the node reported it); or failed, with a reason,
    from any state before applied.
    """

    QUEUED = "queued", "Queued"
    PUBLISHED = "published", "Published"
    SENT = "sent", "Sent"
    APPLIED = "applied", "Applied"
    FAILED = "failed", "Failed"


PENDING_STATES = (State.QUEUED, State.PUBLISHED, State.SENT)


class Parameter(models.TextChoices):
    """Light parameters a multi-node configuration may step."""

    FREQUENCY_HZ = "frequency_hz", "Frequency (Hz)"
    DUTY_CYCLE_PCT = "duty_cycle_pct", "Duty cycle (%)"
    AMPLITUDE_PCT = "amplitude_pct", "Amplitude (%)"
    PHASE_DEG = "phase_deg", "Phase (°)"


# Which parameters each modulation takes.
PARAMETERS = {
    Modulation.OFF: (),
    Modulation.PWM: (Parameter.FREQUENCY_HZ, Parameter.DUTY_CYCLE_PCT),
    Modulation.SIN: (Parameter.FREQUENCY_HZ, Parameter.AMPLITUDE_PCT, Parameter.PHASE_DEG),
}
