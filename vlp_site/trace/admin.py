from django.contrib import admin

from vlp_site.trace.models import TraceEvent


@admin.register(TraceEvent)
class TraceEventAdmin(admin.ModelAdmin):
    list_display = ["time", "testbed", "level", "kind", "message", "actor"]
    list_filter = ["level", "testbed", "kind"]
    search_fields = ["message", "kind"]
    list_select_related = ["testbed", "actor"]
    date_hierarchy = "time"

    def has_add_permission(self, request):
        return False

    def has_change_permission(self, request, obj=None):
        return False
