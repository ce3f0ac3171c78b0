"""Filter fields that refuse a value they cannot read (a 400), rather than ignore it.

django-filter's boolean filter reads ``?enabled=maybe`` as "no filter" and answers
every row, which looks like an answer to the question asked.
"""

from __future__ import annotations

import django_filters
from django import forms
from django.core.exceptions import ValidationError

TRUE_VALUES = ("true", "1")
FALSE_VALUES = ("false", "0")


class StrictBooleanField(forms.Field):
    widget = forms.TextInput

    def to_python(self, value):
        if value in (None, ""):
            return None
        text = str(value).strip().lower()
        if text in TRUE_VALUES:
            return True
        if text in FALSE_VALUES:
            return False
        raise ValidationError("Enter true or false.", code="invalid")


class StrictBooleanFilter(django_filters.BooleanFilter):
    field_class = StrictBooleanField
