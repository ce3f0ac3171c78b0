from django.urls import reverse
from rest_framework import serializers

from detection import limits
from detection.camera import READOUT_AXES
from detection.detectors import available as available_detectors
from detection.models import Capture, Robot
from detection.robot_client import DIRECTIONS
from vlp_site.validators import FiniteFloatField

MAX_FRAME_BYTES = limits.MAX_FRAME_BYTES


class CaptureSerializer(serializers.ModelSerializer):
    testbed = serializers.SlugRelatedField(slug_field="slug", read_only=True)
    created_by = serializers.SlugRelatedField(slug_field="username", read_only=True)
    frame_url = serializers.SerializerMethodField()
    annotated_url = serializers.SerializerMethodField()

    class Meta:
        model = Capture
        fields = [
            "id",
            "testbed",
            "source",
            "state",
            "reason",
            "detector",
            "camera",
            "result",
            "elapsed_ms",
            "frame_url",
            "annotated_url",
            "created_by",
            "created_at",
            "finished_at",
        ]
        read_only_fields = fields

    def _url(self, obj, kind):
        if not getattr(obj, kind):
            return None
        path = reverse("capture-image", kwargs={"slug": obj.testbed.slug, "pk": obj.pk, "kind": kind})
        request = self.context.get("request")
        return request.build_absolute_uri(path) if request else path

    def get_frame_url(self, obj) -> str | None:
        return self._url(obj, "frame")

    def get_annotated_url(self, obj) -> str | None:
        return self._url(obj, "annotated")


class CaptureRequestSerializer(serializers.Serializer):
    """An uploaded frame (multipart ``frame``) with what is known of the camera, or ``source: robot``."""

    source = serializers.ChoiceField(choices=["upload", "robot"], default="upload")
    frame = serializers.FileField(required=False)
    detector = serializers.CharField(required=False, allow_blank=True, default="")
    focal_px = FiniteFloatField(required=False, min_value=limits.UPLOAD_FOCAL_MIN_PX)
    cx = FiniteFloatField(required=False)
    cy = FiniteFloatField(required=False)
    row_time_us = FiniteFloatField(required=False, min_value=limits.UPLOAD_ROW_TIME_MIN_US)
    height_m = FiniteFloatField(required=False, min_value=limits.UPLOAD_HEIGHT_MIN_M)
    exposure_us = FiniteFloatField(required=False, min_value=limits.UPLOAD_EXPOSURE_MIN_US)
    readout_axis = serializers.ChoiceField(
        choices=list(READOUT_AXES),
        required=False,
        help_text="Image axis the sensor's rows advance along: y (image rows, the default) or x (image columns, "
        "a portrait phone photograph).",
    )

    def validate_detector(self, value):
        if value and value not in available_detectors():
            raise serializers.ValidationError(
                f"Unknown detector {value!r}; use one of {', '.join(available_detectors())}."
            )
        return value

    def validate(self, attrs):
        frame = attrs.get("frame")
        if attrs["source"] == "upload" and frame is None:
            raise serializers.ValidationError({"frame": ["Upload a frame (PNG or JPEG), or ask for source 'robot'."]})
        if attrs["source"] == "robot" and frame is not None:
            raise serializers.ValidationError({"frame": ["A robot capture takes its frame from the robot."]})
        if frame is not None and frame.size > MAX_FRAME_BYTES:
            raise serializers.ValidationError({"frame": [f"A frame may be at most {MAX_FRAME_BYTES >> 20} MiB."]})
        return attrs


class RobotSerializer(serializers.ModelSerializer):
    class Meta:
        model = Robot
        fields = ["base_url", "height_m", "fetch_period_s", "last_fetch_at", "last_error"]
        read_only_fields = ["fetch_period_s", "last_fetch_at", "last_error"]


class PeriodicSerializer(serializers.Serializer):
    period_s = FiniteFloatField(min_value=limits.PERIOD_MIN_S, max_value=limits.PERIOD_MAX_S)


class DriveSerializer(serializers.Serializer):
    direction = serializers.ChoiceField(choices=DIRECTIONS)
    speed = FiniteFloatField(
        min_value=limits.DRIVE_SPEED_MIN, max_value=limits.DRIVE_SPEED_MAX, default=limits.DRIVE_SPEED_DEFAULT
    )
    duration_ms = serializers.IntegerField(
        min_value=0, max_value=limits.DRIVE_DURATION_MAX_MS, default=limits.DRIVE_DURATION_DEFAULT_MS
    )


class CameraSettingsSerializer(serializers.Serializer):
    exposure_us = FiniteFloatField(required=False, min_value=limits.EXPOSURE_MIN_US, max_value=limits.EXPOSURE_MAX_US)
    gain = FiniteFloatField(required=False, min_value=limits.GAIN_MIN, max_value=limits.GAIN_MAX)
    width = serializers.IntegerField(
        required=False, min_value=limits.FRAME_SIDE_MIN_PX, max_value=limits.FRAME_SIDE_MAX_PX
    )
    height = serializers.IntegerField(
        required=False, min_value=limits.FRAME_SIDE_MIN_PX, max_value=limits.FRAME_SIDE_MAX_PX
    )
