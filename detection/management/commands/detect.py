"""``manage.py detect [--detector NAME] [--camera FILE] [--nodes FILE] [--json] IMAGE…``"""

from django.core.management.base import BaseCommand, CommandError

from detection.cli import detect_images
from detection.detectors import DEFAULT_DETECTOR, available
from detection.inputs import InputError


class Command(BaseCommand):
    help = "Find, fingerprint and identify nodes in frames and locate the camera; one line per image."
    requires_system_checks = []

    def add_arguments(self, parser):
        parser.add_argument("images", nargs="+", metavar="IMAGE")
        parser.add_argument(
            "--detector", default=None, help=f"one of {', '.join(available())} (default {DEFAULT_DETECTOR})"
        )
        parser.add_argument(
            "--camera",
            default=None,
            help='JSON {"focal_px", "height_m", "cx", "cy", "row_time_us", "exposure_us", '
            '"readout_axis": "y" (sensor rows are image rows, the default) or "x" (image columns)}',
        )
        parser.add_argument(
            "--nodes", default=None, help='JSON [{"name", "x", "y", "modulation", "frequency_hz", "duty_cycle"}]'
        )
        parser.add_argument("--json", action="store_true", help="one JSON object per image per line")

    def handle(self, *args, **options):
        try:
            failures = detect_images(
                options["images"],
                self.stdout,
                detector=options["detector"],
                camera_path=options["camera"],
                nodes_path=options["nodes"],
                as_json=options["json"],
            )
        except InputError as exc:
            raise CommandError(str(exc)) from None
        if failures:
            raise CommandError("; ".join(failures))
