"""The syntax of a testbed's application id in each network server.

The id becomes one level of MQTT topics and filters
(``application/{id}/device/+/event/+``, ``v3/{id}/devices/…``): a ``/``, ``+``
or ``#`` in it would subscribe the listener, or a console, to other
applications' traffic, or make the broker client refuse the filter. Each network
server's own rule is stricter than that, and is the one applied.
"""

from __future__ import annotations

import re

from django.conf import settings
from django.core.exceptions import ValidationError

# ChirpStack v4: the application's UUID, as its topics spell it (lowercase).
CHIRPSTACK_APPLICATION_ID = re.compile(r"^[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}$")
# The Things Stack v3: an entity id (lorawan-stack's ID rule: 3–36 of a-z, 0-9 and
# single dashes, starting and ending alphanumeric), optionally ``@tenant`` (same rule).
_TTS_ID = r"[a-z0-9](?:-?[a-z0-9]){2,35}"
TTS_APPLICATION_ID = re.compile(rf"^{_TTS_ID}(?:@{_TTS_ID})?$")
# The virtual network server: any single topic level of letters, digits and ``._@-``.
VIRTUAL_APPLICATION_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._@-]{0,99}$")

RULES = {
    "chirpstack": (CHIRPSTACK_APPLICATION_ID, "a ChirpStack application id is its UUID in lowercase"),
    "tts": (
        TTS_APPLICATION_ID,
        "a The Things Stack application id is 3–36 lowercase letters, digits and single dashes, "
        "starting and ending with a letter or digit, optionally followed by @tenant-id",
    ),
    "virtual": (VIRTUAL_APPLICATION_ID, "an application id is letters, digits and . _ @ - (no / + # or spaces)"),
}


def application_id_problem(value: str, network_server: str) -> str | None:
    """Why ``value`` is no application id of ``network_server``, or None when it is one."""
    pattern, rule = RULES[network_server]
    return None if pattern.fullmatch(value) else rule


def validate_application_id(value: str) -> None:
    """Model validator: the deployment's network server's syntax (blank is allowed: not set yet)."""
    if value == "":
        return
    problem = application_id_problem(value, settings.NETWORK_SERVER)
    if problem:
        raise ValidationError(f"Not a valid application id: {problem}.", code="invalid_application_id")
