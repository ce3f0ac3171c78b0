"""The Django admin keeps the node inventory; every change goes through the services."""

from django.contrib import admin

from nodes import services
from nodes.models import Membership, Node, Testbed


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


@admin.register(Node)
class NodeAdmin(admin.ModelAdmin):
    list_display = ["name", "testbed", "dev_eui", "enabled", "last_seen_at", "battery_mv"]
    list_filter = ["testbed", "enabled"]
    search_fields = ["name", "dev_eui"]
    list_select_related = ["testbed"]
    readonly_fields = ["created_by", "created_at", "last_seen_at", "battery_mv", "temperature_c"]
    fieldsets = [
        (None, {"fields": ["testbed", "name", "dev_eui", "join_eui", "description", "enabled"]}),
        ("Ceiling position (m)", {"fields": [("x", "y", "z")]}),
        ("Health", {"fields": ["last_seen_at", "battery_mv", "temperature_c", "created_by", "created_at"]}),
    ]

    def get_inlines(self, request, obj):
        # The configuration history lives in the configs app, which registers its inline here.
        return [*self.inlines, *NODE_INLINES]

    def get_readonly_fields(self, request, obj=None):
        # A node's identity (testbed, DevEUI) is fixed once created, as in the API.
        fixed = ["testbed", "dev_eui"] if obj else []
        return [*self.readonly_fields, *fixed]

    def save_model(self, request, obj, form, change):
        if change:
            fields = {name: form.cleaned_data[name] for name in form.changed_data if name in services.NODE_FIELDS}
            obj.refresh_from_db()
            services.update_node(obj, user=request.user, **fields)
        else:
            fields = {name: getattr(obj, name) for name in services.NODE_FIELDS}
            created = services.add_node(testbed=obj.testbed, user=request.user, **fields)
            obj.pk = created.pk

    def delete_model(self, request, obj):
        services.delete_node(obj, user=request.user)

    def delete_queryset(self, request, queryset):
        for node in queryset.select_related("testbed"):
            services.delete_node(node, user=request.user)


# Filled by apps that show per-node history without nodes importing them.
NODE_INLINES: list = []


@admin.register(Membership)
class MembershipAdmin(admin.ModelAdmin):
    list_display = ["user", "testbed", "role", "created_at"]
    list_filter = ["role", "testbed"]
    search_fields = ["user__username", "testbed__name"]
    autocomplete_fields = ["user"]
