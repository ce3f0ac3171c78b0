from django.contrib import admin

from detection.models import Capture, Robot


@admin.register(Robot)
class RobotAdmin(admin.ModelAdmin):
    list_display = ["testbed", "base_url", "height_m", "fetch_period_s", "last_fetch_at", "last_error"]
    readonly_fields = ["last_fetch_at", "last_error"]


@admin.register(Capture)
class CaptureAdmin(admin.ModelAdmin):
    list_display = ["id", "testbed", "source", "state", "detector", "elapsed_ms", "created_by", "created_at"]
    list_filter = ["testbed", "state", "source"]
    list_select_related = ["testbed", "created_by"]
    readonly_fields = [f.name for f in Capture._meta.fields]

    def has_add_permission(self, request):
        return False

    def has_change_permission(self, request, obj=None):
        return False
