"""Numbers and text that every boundary refuses in the same words (API, forms, models).

A non-finite float (``1e309`` parses as infinity, ``"NaN"`` as not-a-number) would
be stored, then break every page and JSON answer that shows it; DRF's FloatField
accepts them, Django's form field does not. Models carry ``validate_finite`` so
their ModelSerializers and admin forms refuse them too; plain serializers use
``FiniteFloatField``.
"""

from __future__ import annotations

import math

from django.core.exceptions import ValidationError
from rest_framework import serializers

NOT_FINITE = "Enter a finite number (not infinity or NaN)."


def validate_finite(value) -> None:
    if value is not None and not math.isfinite(value):
        raise ValidationError(NOT_FINITE, code="not_finite")


class FiniteFloatField(serializers.FloatField):
    default_error_messages = {"not_finite": NOT_FINITE}

    def to_internal_value(self, data):
        value = super().to_internal_value(data)
        if not math.isfinite(value):
            self.fail("not_finite")
        return value
