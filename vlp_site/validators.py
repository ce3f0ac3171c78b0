"""Numbers and text that every boundary refuses in the same words (API, forms, models).

A related object named by text (``TextSlugRelatedField``) is looked up only when
the name is text without NUL: PostgreSQL refuses a NUL in a query with an error
(a 500), where no such object exists.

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


class TextSlugRelatedField(serializers.SlugRelatedField):
    """DRF's ``SlugRelatedField`` that answers "does not exist" for a name no row can have
    (not text or a number, or holding NUL) instead of asking the database."""

    def to_internal_value(self, data):
        self.refuse_impossible(data)
        return super().to_internal_value(data)

    def refuse_impossible(self, data) -> None:
        if isinstance(data, bool) or not isinstance(data, str | int):
            self.fail("invalid")
        if "\x00" in str(data):
            self.fail("does_not_exist", slug_name=self.slug_field, value=str(data).replace("\x00", "\\x00"))
