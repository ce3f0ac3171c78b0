"""The Django admin keeps the node inventory; every change goes through the services."""

from contextlib import contextmanager

from django import forms
from django.contrib import admin
from django.core.exceptions import ValidationError

from nodes import services
from nodes.models import Membership, Node, Testbed
from nodes.network_servers import NetworkServerUnavailable


class MembershipInline(admin.TabularInline):
    model = Membership
    extra = 0
    autocomplete_fields = ["user"]


@admin.register(Testbed)
class TestbedAdmin(admin.ModelAdmin):
    list_display = ["name", "slug", "region", "application_id", "downlink_fport", "rx2_data_rate"]
    search_fields = ["name", "slug"]
    list_filter = ["region"]
    prepopulated_fields = {"slug": ["name"]}
    inlines = [MembershipInline]


class NodeAddForm(forms.ModelForm):
    """The add form: add a device the network server has, or create it there too with its AppKey.

    The AppKey field never shows a value and the key is not stored: it goes to the
    network server while the form is validated (so a refusal shows on the form) and
    is dropped.
    """

    create_in_network_server = forms.BooleanField(
        required=False,
        label="Create in the network server",
        help_text="Unticked: the device exists in the network server already; only add it here.",
    )
    app_key = forms.CharField(
        required=False,
        label="AppKey",
        widget=forms.PasswordInput(render_value=False),
        help_text="LoRaWAN 1.0.x AppKey (32 hex digits), needed to create the device. Never stored.",
    )

    class Meta:
        model = Node
        fields = ["testbed", "name", "dev_eui", "join_eui", "description", "enabled", "x", "y", "z"]

    def clean(self):
        cleaned = super().clean()
        create, app_key = cleaned.get("create_in_network_server"), cleaned.get("app_key")
        if create and not app_key:
            self.add_error("app_key", "Creating the device in the network server needs its AppKey.")
        if app_key and not create:
            self.add_error("app_key", "An AppKey is only used when creating the device in the network server.")
        return cleaned

    def _post_clean(self):
        # After the model's own validation (uniqueness included), so the node does not
        # exist yet when it is checked; a refusal still lands on the form.
        super()._post_clean()
        self.created_node = None
        if self.errors or not self.cleaned_data.get("create_in_network_server"):
            return
        cleaned = self.cleaned_data
        app_key = cleaned.pop("app_key")
        fields = {name: cleaned.get(name) for name in services.NODE_FIELDS if name in cleaned}
        try:
            with network_server_refusals():
                self.created_node = services.create_node(
                    testbed=cleaned["testbed"], user=self.request_user, app_key=app_key, **fields
                )
        except ValidationError as exc:
            self.add_error(None, exc.messages)


@contextmanager
def network_server_refusals():
    try:
        yield
    except NetworkServerUnavailable as exc:
        raise ValidationError(str(exc)) from None


@admin.register(Node)
class NodeAdmin(admin.ModelAdmin):
    list_display = ["name", "testbed", "dev_eui", "enabled", "retired_at", "last_seen_at", "battery_mv"]
    list_filter = ["testbed", "enabled"]
    search_fields = ["name", "dev_eui"]
    list_select_related = ["testbed"]
    readonly_fields = ["created_by", "created_at", "last_seen_at", "battery_mv", "temperature_c"]
    fieldsets = [
        (None, {"fields": ["testbed", "name", "dev_eui", "join_eui", "description", "enabled"]}),
        ("Ceiling position (m)", {"fields": [("x", "y", "z")]}),
        ("Health", {"fields": ["last_seen_at", "battery_mv", "temperature_c", "created_by", "created_at"]}),
    ]

    def get_form(self, request, obj=None, **kwargs):
        if obj is None:
            kwargs["form"] = NodeAddForm
        form = super().get_form(request, obj, **kwargs)
        form.request_user = request.user
        return form

    def get_fieldsets(self, request, obj=None):
        if obj is None:
            return [
                *self.fieldsets[:2],
                ("Network server", {"fields": ["create_in_network_server", "app_key"]}),
            ]
        return self.fieldsets

    def get_inlines(self, request, obj):
        # The extension point for apps above nodes: a ModelAdmin registered on this site
        # may name a ``node_inline`` (configs' configuration history), shown on the
        # node's page. nodes imports none of them, and they change nothing of this class.
        extra = [
            model_admin.node_inline
            for model_admin in self.admin_site._registry.values()
            if getattr(model_admin, "node_inline", None) is not None
        ]
        return [*self.inlines, *extra]

    def get_readonly_fields(self, request, obj=None):
        # A node's identity (testbed, DevEUI) is fixed once created, as in the API.
        fixed = ["testbed", "dev_eui"] if obj else []
        return [*self.readonly_fields, *fixed]

    def save_model(self, request, obj, form, change):
        if change:
            fields = {name: form.cleaned_data[name] for name in form.changed_data if name in services.NODE_FIELDS}
            obj.refresh_from_db()
            services.update_node(obj, user=request.user, **fields)
        elif getattr(form, "created_node", None) is not None:
            obj.pk = form.created_node.pk  # created in the network server and saved by the form's clean()
        else:
            fields = {name: getattr(obj, name) for name in services.NODE_FIELDS}
            created = services.add_node(testbed=obj.testbed, user=request.user, **fields)
            obj.pk = created.pk

    def delete_model(self, request, obj):
        services.retire_node(obj, user=request.user)

    def delete_queryset(self, request, queryset):
        for node in queryset.select_related("testbed"):
            services.retire_node(node, user=request.user)


@admin.register(Membership)
class MembershipAdmin(admin.ModelAdmin):
    list_display = ["user", "testbed", "role", "created_at"]
    list_filter = ["role", "testbed"]
    search_fields = ["user__username", "testbed__name"]
    autocomplete_fields = ["user"]
