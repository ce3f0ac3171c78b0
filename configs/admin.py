"""Configurations are history: the admin shows them, and never edits them."""

from django.contrib import admin

from configs.models import Configuration, NodeConfiguration


class ReadOnlyMixin:
    def has_add_permission(self, request, obj=None):
        return False

    def has_change_permission(self, request, obj=None):
        return False

    def has_delete_permission(self, request, obj=None):
        return False


class _NodeConfigurationRows(ReadOnlyMixin, admin.TabularInline):
    model = NodeConfiguration
    extra = 0

    @admin.display(description="light")
    def describe_light(self, obj):
        return obj.describe_light()

    @admin.display(description="payload")
    def payload_hex(self, obj):
        return bytes(obj.payload).hex()


class NodeConfigurationHistoryInline(_NodeConfigurationRows):
    """A node's configuration history, newest first, on the node's admin page."""

    fk_name = "node"
    ordering = ["-queued_at", "-pk"]
    fields = ["configuration", "describe_light", "state", "reason", "achieved_frequency_hz", "queued_at", "applied_at"]
    readonly_fields = fields
    show_change_link = True
    verbose_name_plural = "configuration history"


class NodeConfigurationInline(_NodeConfigurationRows):
    """The node rows of one configuration, in their order."""

    fk_name = "configuration"
    ordering = ["position", "pk"]
    fields = ["position", "node", "describe_light", "payload_hex", "state", "reason", "achieved_frequency_hz"]
    readonly_fields = fields


@admin.register(Configuration)
class ConfigurationAdmin(ReadOnlyMixin, admin.ModelAdmin):
    list_display = ["id", "testbed", "modulation", "created_by", "created_at", "node_count"]
    list_filter = ["testbed", "modulation"]
    date_hierarchy = "created_at"
    list_select_related = ["testbed", "created_by"]
    inlines = [NodeConfigurationInline]

    def has_view_permission(self, request, obj=None):
        return request.user.is_staff

    @admin.display(description="nodes")
    def node_count(self, obj):
        return len(obj.node_order)


@admin.register(NodeConfiguration)
class NodeConfigurationAdmin(ReadOnlyMixin, admin.ModelAdmin):
    list_display = ["id", "node", "configuration", "modulation", "state", "reason", "queued_at"]
    list_filter = ["state", "modulation", "node__testbed"]
    search_fields = ["node__name", "node__dev_eui", "downlink_id"]
    list_select_related = ["node", "configuration"]
    # Shown on each node's admin page: nodes' NodeAdmin collects the ``node_inline`` of
    # the ModelAdmins registered on its site (nodes/admin.py, NodeAdmin.get_inlines).
    node_inline = NodeConfigurationHistoryInline

    def has_view_permission(self, request, obj=None):
        return request.user.is_staff
