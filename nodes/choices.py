"""Enumerations of the node inventory."""

from django.db import models


class Role(models.TextChoices):
    """A member's role in a testbed; each role includes the rights of those before it."""

    VIEWER = "viewer", "Viewer"  # reads everything of the testbed
    OPERATOR = "operator", "Operator"  # also configures lights
    MANAGER = "manager", "Manager"  # also manages nodes and members

    @classmethod
    def rank(cls, role: str) -> int:
        return [cls.VIEWER, cls.OPERATOR, cls.MANAGER].index(role)


class Region(models.TextChoices):
    """LoRaWAN regional parameter sets (RP002) a testbed's gateway can use."""

    EU868 = "EU868", "EU868"
    US915 = "US915", "US915"
    AU915 = "AU915", "AU915"
    AS923 = "AS923", "AS923"
    IN865 = "IN865", "IN865"
    KR920 = "KR920", "KR920"
