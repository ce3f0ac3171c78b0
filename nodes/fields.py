"""Model fields of the node inventory."""

from django import forms
from django.core.exceptions import ValidationError
from django.db import models

from nodes.eui import normalize_eui


class EUIField(models.CharField):
    """An EUI-64 stored as 16 lowercase hex digits, accepted in any usual spelling.

    ``to_python`` runs in ``full_clean`` before the validators, so a form (the
    admin) may be given ``70-B3-D5-…`` and the row still holds ``70b3d5…``.
    """

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("max_length", 16)
        super().__init__(*args, **kwargs)

    def to_python(self, value):
        value = super().to_python(value)
        if value in (None, ""):
            return value
        return normalize_eui(value)

    def get_prep_value(self, value):
        # Saves and lookups use the canonical form too, but a lookup by something
        # that is no EUI must find nothing rather than raise; the column's CHECK
        # constraint still refuses to store it.
        value = models.Field.get_prep_value(self, value)
        if value in (None, ""):
            return value
        try:
            return normalize_eui(value)
        except ValidationError:
            return value

    def formfield(self, **kwargs):
        # Room for separators: "70-B3-D5-7E-D0-00-01-02" is 23 characters.
        return super().formfield(**{"form_class": forms.CharField, "max_length": 32, **kwargs})
