"""The node inventory's forms. They check only what HTML cannot carry; the rules are the services'
(``nodes.services``), whose messages land beside the field they name (``add_service_errors``)."""

from django import forms

from portal.forms.errors import ServiceErrorsMixin

CREATE, ADD = "create", "add"


class NodeForm(ServiceErrorsMixin, forms.Form):
    unique_together_field = "name"
    mode = forms.ChoiceField(
        label="Where",
        choices=[
            (CREATE, "Create the device in the network server and add it here"),
            (ADD, "Add it here only (the device exists in the network server already)"),
        ],
        initial=ADD,
        widget=forms.RadioSelect,
    )
    name = forms.CharField(max_length=100)
    dev_eui = forms.CharField(
        label="DevEUI", max_length=32, help_text="16 hex digits; separators (':', '-', spaces) and case do not matter."
    )
    join_eui = forms.CharField(label="JoinEUI", max_length=32, required=False)
    app_key = forms.CharField(
        label="AppKey",
        required=False,
        max_length=64,
        strip=True,
        # Never rendered back, not even after an error: the key is entered once.
        widget=forms.PasswordInput(render_value=False, attrs={"autocomplete": "new-password", "spellcheck": "false"}),
        help_text="32 hex digits, only when creating the device in the network server; "
        "sent there and nowhere else, never stored or shown again.",
    )
    description = forms.CharField(required=False, widget=forms.Textarea(attrs={"rows": 2}))
    x = forms.FloatField(label="x (m)", required=False)
    y = forms.FloatField(label="y (m)", required=False)
    z = forms.FloatField(label="z (m)", required=False)
    enabled = forms.BooleanField(required=False, initial=True)

    def clean(self):
        data = super().clean()
        # The API's rules (nodes.api.serializers.NodeCreateSerializer), in its words.
        if data.get("mode") == CREATE and not data.get("app_key"):
            self.add_error("app_key", "Creating the device in the network server needs its AppKey.")
        if data.get("mode") == ADD and data.get("app_key"):
            self.add_error("app_key", "An AppKey is only used when creating the device in the network server.")
        return data

    def node_fields(self) -> dict:
        keys = ("name", "dev_eui", "join_eui", "description", "x", "y", "z", "enabled")
        return {key: self.cleaned_data[key] for key in keys}


class NodeEditForm(ServiceErrorsMixin, forms.Form):
    """A node's settings; its testbed and DevEUI are its identity and stay."""

    unique_together_field = "name"

    name = forms.CharField(max_length=100)
    join_eui = forms.CharField(label="JoinEUI", max_length=32, required=False)
    description = forms.CharField(required=False, widget=forms.Textarea(attrs={"rows": 2}))
    x = forms.FloatField(label="x (m)", required=False)
    y = forms.FloatField(label="y (m)", required=False)
    z = forms.FloatField(label="z (m)", required=False)
    enabled = forms.BooleanField(required=False)

    @classmethod
    def of(cls, node) -> "NodeEditForm":
        return cls(initial={name: getattr(node, name) for name in cls.base_fields}, prefix="edit")


class DevEUIForm(ServiceErrorsMixin, forms.Form):
    """Retire a node named by its DevEUI (typed or pasted, in any spelling)."""

    dev_eui = forms.CharField(label="DevEUI", max_length=32)


class PurgeForm(forms.Form):
    understood = forms.BooleanField(
        label="I understand: the node and its whole configuration history are erased for good.",
        error_messages={"required": "Tick this to purge; retiring keeps the history."},
    )
