"""EUI-64 identifiers (DevEUI, JoinEUI) as the platform stores them.

Users paste EUIs in every form a network server or a label shows them:
``70-B3-D5-7E-D0-00-01-02``, ``70:b3:d5:…``, ``70B3 D57E …``. We accept any of
these and store 16 lowercase hex digits, the form ChirpStack's topics use.
"""

import re

from django.core.exceptions import ValidationError

_SEPARATORS = re.compile(r"[\s:\-_.]")
_HEX16 = re.compile(r"^[0-9a-f]{16}$")


def normalize_eui(value: str) -> str:
    """Return ``value`` as 16 lowercase hex digits, or raise ``ValidationError``."""
    if not isinstance(value, str):
        raise ValidationError("An EUI must be a string of 16 hex digits.", code="invalid_eui")
    compact = _SEPARATORS.sub("", value).lower()
    if compact.startswith("0x"):
        compact = compact[2:]
    if not _HEX16.match(compact):
        raise ValidationError(
            "%(value)s is not an EUI-64: expected 16 hex digits, optionally separated by ':', '-' or spaces.",
            code="invalid_eui",
            params={"value": value},
        )
    return compact


def validate_stored_eui(value: str) -> None:
    """Validator for model fields that already hold the normalised form."""
    if not _HEX16.match(value or ""):
        raise ValidationError("An EUI is stored as 16 lowercase hex digits.", code="invalid_eui")
