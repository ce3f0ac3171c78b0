"""What a node's light looks like to the pipeline: its fingerprint and, for a node of
known position, its applied light."""

from __future__ import annotations

from dataclasses import dataclass, field

MODULATIONS = ("pwm", "sin")


@dataclass(frozen=True)
class Fingerprint:
    """A light's fingerprint as measured or applied.

    ``duty_cycle`` is the bright fraction of a period (0–1); for a sine it is the
    fraction above the mean, 0.5 in theory. ``confidence`` is 1.0 for an applied
    light and the estimator's belief (0–1) for a measured one.
    """

    modulation: str
    frequency_hz: float
    duty_cycle: float
    confidence: float = 1.0

    def to_dict(self) -> dict:
        """The ``fingerprint`` object of the ``detect`` JSON contract."""
        return {
            "modulation": self.modulation,
            "frequency_hz": round(float(self.frequency_hz), 2),
            "duty_cycle": round(float(self.duty_cycle), 3),
        }


@dataclass(frozen=True)
class NodeLight:
    """A node of the testbed at a known ceiling position with its current applied light."""

    name: str
    x: float
    y: float
    modulation: str
    frequency_hz: float
    duty_cycle: float
    extra: dict = field(default_factory=dict, compare=False)

    @property
    def fingerprint(self) -> Fingerprint:
        return Fingerprint(self.modulation, self.frequency_hz, self.duty_cycle)

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "x": self.x,
            "y": self.y,
            "modulation": self.modulation,
            "frequency_hz": self.frequency_hz,
            "duty_cycle": self.duty_cycle,
        }
