from django.contrib import admin
from django.core.exceptions import PermissionDenied
from django.http import Http404
from django.urls import path, reverse
from django.utils.html import format_html

from detection.files import stored_image_response
from detection.models import Capture, Robot

_IMAGES = ("frame", "annotated")


@admin.register(Robot)
class RobotAdmin(admin.ModelAdmin):
    list_display = ["testbed", "base_url", "height_m", "fetch_period_s", "last_fetch_at", "last_error"]
    readonly_fields = ["last_fetch_at", "last_error"]


@admin.register(Capture)
class CaptureAdmin(admin.ModelAdmin):
    """Captures, read-only. Their frames are served by this admin (staff with the view
    permission only), never as public media files: ``MEDIA_URL`` is not routed."""

    list_display = ["id", "testbed", "source", "state", "detector", "elapsed_ms", "created_by", "created_at"]
    list_filter = ["testbed", "state", "source"]
    list_select_related = ["testbed", "created_by"]
    readonly_fields = [f"{f.name}_link" if f.name in _IMAGES else f.name for f in Capture._meta.fields]

    def has_add_permission(self, request):
        return False

    def has_change_permission(self, request, obj=None):
        return False

    def get_urls(self):
        image = path(
            "<path:object_id>/image/<str:kind>/",
            self.admin_site.admin_view(self.image_view),
            name="detection_capture_image",
        )
        return [image, *super().get_urls()]

    def image_view(self, request, object_id, kind):
        if kind not in _IMAGES:
            raise Http404("No such image.")
        capture = self.get_object(request, object_id)
        if capture is None:
            raise Http404("No such capture.")
        if not self.has_view_permission(request, capture):
            raise PermissionDenied
        stored = getattr(capture, kind)
        if not stored:
            raise Http404("This capture has no such image.")
        # Typed by the file's first bytes, never by the name the uploader chose.
        return stored_image_response(stored, f"capture-{capture.pk}-{kind}")

    def _image_link(self, capture, kind):
        if not getattr(capture, kind):
            return "-"
        url = reverse(f"{self.admin_site.name}:detection_capture_image", args=[capture.pk, kind])
        return format_html('<a href="{}">{}</a>', url, getattr(capture, kind).name)

    @admin.display(description="frame")
    def frame_link(self, capture):
        return self._image_link(capture, "frame")

    @admin.display(description="annotated")
    def annotated_link(self, capture):
        return self._image_link(capture, "annotated")
