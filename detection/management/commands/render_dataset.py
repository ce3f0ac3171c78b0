"""``manage.py render_dataset DIR --frames N --seed S [--preset thesis|hard]``"""

from django.core.management.base import BaseCommand, CommandError

from detection.cli import render
from detection.inputs import InputError
from detection.render import PRESETS


class Command(BaseCommand):
    help = "Render synthetic rolling-shutter frames with ground truth into DIR."
    requires_system_checks = []

    def add_arguments(self, parser):
        parser.add_argument("directory", metavar="DIR")
        parser.add_argument("--frames", type=int, required=True)
        parser.add_argument("--seed", type=int, required=True)
        parser.add_argument("--preset", choices=PRESETS, default="thesis")

    def handle(self, *args, **options):
        try:
            path = render(options["directory"], options["frames"], options["seed"], options["preset"], self.stderr)
        except (InputError, OSError) as exc:
            raise CommandError(str(exc)) from None
        self.stdout.write(f"wrote {options['frames']} frames and {path}")
