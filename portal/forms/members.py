"""The members page's forms: a user is found by the API's own serializer, so both say the same."""

from django import forms

from nodes.api.serializers import MemberSerializer
from nodes.choices import Role
from portal.forms.errors import ServiceErrorsMixin


class MemberAddForm(ServiceErrorsMixin, forms.Form):
    username = forms.CharField(max_length=150, widget=forms.TextInput(attrs={"autocomplete": "off"}))
    role = forms.ChoiceField(choices=Role.choices, initial=Role.VIEWER)

    def clean(self):
        data = super().clean()
        if self.errors:
            return data
        incoming = MemberSerializer(data={"username": data["username"], "role": data["role"]})
        if not incoming.is_valid():
            for key, messages in incoming.errors.items():
                self.add_error(key if key in self.fields else None, [str(m) for m in messages])
            return data
        data["user"] = incoming.validated_data["user"]
        return data


class MemberRoleForm(forms.Form):
    role = forms.ChoiceField(choices=Role.choices)
