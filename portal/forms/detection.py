"""Forms of the Detection page: what a person types, checked with the bounds the API uses.

The forms only parse; every rule about robots and captures is the service's
(``detection.services``), whose messages the view puts beside the field at fault.
"""

from django import forms

from detection import limits
from detection.detectors import available as available_detectors
from detection.robot_client import DIRECTIONS

DIRECTION_LABELS = {
    "forward": "Forward",
    "backward": "Backward",
    "left": "Left",
    "right": "Right",
    "rotate_left": "Rotate left",
    "rotate_right": "Rotate right",
    "stop": "Stop",
}


class _PanelForm(forms.Form):
    """The page holds several forms: each one's element ids start with its own prefix."""

    id_prefix = ""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("auto_id", f"{self.id_prefix}_%s")
        super().__init__(*args, **kwargs)


def _detector_choices():
    return [("", "Default")] + [(name, name) for name in available_detectors()]


class RobotForm(_PanelForm):
    """Where the robot is; the address is checked by the model (allowed origins), not here."""

    id_prefix = "robot"

    base_url = forms.CharField(label="Robot address", max_length=200)
    height_m = forms.FloatField(label="Ceiling height above the lens (m)", required=False)


class FetchForm(_PanelForm):
    id_prefix = "fetch"
    detector = forms.ChoiceField(label="Detector", required=False, choices=_detector_choices)


class PeriodicForm(_PanelForm):
    id_prefix = "periodic"
    period_s = forms.FloatField(
        label="Period (s)", min_value=limits.PERIOD_MIN_S, max_value=limits.PERIOD_MAX_S, initial=2
    )


class CameraForm(_PanelForm):
    """Camera settings; an empty field leaves that setting as the robot has it."""

    id_prefix = "camera"

    exposure_us = forms.FloatField(
        label="Exposure (µs)", required=False, min_value=limits.EXPOSURE_MIN_US, max_value=limits.EXPOSURE_MAX_US
    )
    gain = forms.FloatField(label="Gain", required=False, min_value=limits.GAIN_MIN, max_value=limits.GAIN_MAX)
    width = forms.IntegerField(
        label="Width (px)", required=False, min_value=limits.FRAME_SIDE_MIN_PX, max_value=limits.FRAME_SIDE_MAX_PX
    )
    height = forms.IntegerField(
        label="Height (px)", required=False, min_value=limits.FRAME_SIDE_MIN_PX, max_value=limits.FRAME_SIDE_MAX_PX
    )

    def settings(self) -> dict:
        """The settings to send: the fields that were filled in."""
        return {key: value for key, value in self.cleaned_data.items() if value is not None}

    def clean(self):
        cleaned = super().clean()
        if not self.errors and not any(value is not None for value in cleaned.values()):
            raise forms.ValidationError("Fill in at least one setting to change.")
        return cleaned


class DriveForm(_PanelForm):
    id_prefix = "drive"
    direction = forms.ChoiceField(label="Direction", choices=[(d, DIRECTION_LABELS[d]) for d in DIRECTIONS])
    speed = forms.FloatField(
        label="Speed (fraction of full speed)",
        min_value=limits.DRIVE_SPEED_MIN,
        max_value=limits.DRIVE_SPEED_MAX,
        initial=limits.DRIVE_SPEED_DEFAULT,
    )
    duration_ms = forms.IntegerField(
        label="Duration (ms)",
        min_value=0,
        max_value=limits.DRIVE_DURATION_MAX_MS,
        initial=limits.DRIVE_DURATION_DEFAULT_MS,
    )


class UploadForm(_PanelForm):
    """A frame from disk with what is known of its camera (the pipeline localises only with the geometry)."""

    id_prefix = "upload"

    frame = forms.FileField(label="Frame (PNG or JPEG)")
    detector = forms.ChoiceField(label="Detector", required=False, choices=_detector_choices)
    focal_px = forms.FloatField(label="Focal length (px)", required=False, min_value=limits.UPLOAD_FOCAL_MIN_PX)
    cx = forms.FloatField(label="Principal point u (px)", required=False)
    cy = forms.FloatField(label="Principal point v (px)", required=False)
    row_time_us = forms.FloatField(label="Row time (µs)", required=False, min_value=limits.UPLOAD_ROW_TIME_MIN_US)
    height_m = forms.FloatField(
        label="Ceiling height above the lens (m)", required=False, min_value=limits.UPLOAD_HEIGHT_MIN_M
    )
    exposure_us = forms.FloatField(label="Exposure (µs)", required=False, min_value=limits.UPLOAD_EXPOSURE_MIN_US)

    def clean_frame(self):
        frame = self.cleaned_data["frame"]
        if frame.size > limits.MAX_FRAME_BYTES:
            raise forms.ValidationError(f"A frame may be at most {limits.MAX_FRAME_BYTES >> 20} MiB.")
        return frame
