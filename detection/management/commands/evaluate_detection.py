"""``manage.py evaluate_detection DIR [--detector NAME …] [--report FILE]``"""

import json

from django.core.management.base import BaseCommand, CommandError

from detection.cli import evaluate_directory
from detection.inputs import InputError


class Command(BaseCommand):
    help = "Score detectors on a rendered dataset side by side and write an HTML report of every miss and false alarm."
    requires_system_checks = []

    def add_arguments(self, parser):
        parser.add_argument("directory", metavar="DIR")
        parser.add_argument(
            "--detector", action="append", dest="detectors", metavar="NAME", help="repeatable; default: all"
        )
        parser.add_argument("--report", default=None, help="HTML report path (default DIR/report.html)")
        parser.add_argument("--json", action="store_true", help="print the figures as JSON")
        parser.add_argument(
            "--repeats",
            type=int,
            default=3,
            help="runs of each frame: the fastest is timed, the first shown beside it (default 3)",
        )

    def handle(self, *args, **options):
        if options["repeats"] < 1:
            raise CommandError("--repeats must be at least 1")
        try:
            summaries, report = evaluate_directory(
                options["directory"], options["detectors"], options["report"], self.stderr, options["repeats"]
            )
        except (InputError, OSError) as exc:
            raise CommandError(str(exc)) from None
        if options["json"]:
            self.stdout.write(json.dumps(summaries, indent=1))
        else:
            self.stdout.write(self._table(summaries))
        self.stdout.write(f"report: {report}")

    @staticmethod
    def _table(summaries: dict) -> str:
        names = list(summaries)
        rows = [
            ("precision", lambda s: f"{s['precision']:.4f}"),
            ("recall", lambda s: f"{s['recall']:.4f}"),
            ("F1", lambda s: f"{s['f1']:.4f}"),
            ("TP / FP / FN", lambda s: f"{s['tp']}/{s['fp']}/{s['fn']}"),
            ("id correct/wrong/unknown", lambda s: "{correct}/{wrong}/{unknown}".format(**s["identification"])),
            ("resolvable named", lambda s: _share(s["identification"]["resolvable"], "accuracy")),
            (
                "resolvable freq within 1 %",
                lambda s: _share(s["identification"]["resolvable"], "frequency_within_1pct"),
            ),
            (
                "position err median/p95 m",
                lambda s: f"{s['localisation']['position_error_m_median']}/{s['localisation']['position_error_m_p95']}",
            ),
            (
                "yaw err median/p95 deg",
                lambda s: f"{s['localisation']['yaw_error_deg_median']}/{s['localisation']['yaw_error_deg_p95']}",
            ),
            ("ms/frame median", lambda s: f"{s['ms_per_frame_median']}"),
        ]
        # The speed targets are per frame size: each size's median, and its first runs'.
        sizes = sorted({size for s in summaries.values() for size in s["ms_per_frame_median_by_size"]})
        rows += [(f"  {size} best / first run", _times(size)) for size in sizes]
        width = max(len(r[0]) for r in rows) + 2
        lines = [" " * width + "".join(f"{n:>26}" for n in names)]
        for label, fmt in rows:
            lines.append(label.ljust(width) + "".join(f"{fmt(summaries[n]):>26}" for n in names))
        return "\n".join(lines)


def _times(size: str):
    def fmt(s: dict) -> str:
        best, first = s["ms_per_frame_median_by_size"], s["ms_per_frame_median_first_run_by_size"]
        return f"{best[size]} / {first[size]}" if size in best else "-"

    return fmt


def _share(resolvable: dict, key: str) -> str:
    """A share of the resolvable nodes, their count and its 95 % interval."""
    if resolvable[key] is None:
        return "-"
    low, high = resolvable[f"{key}_ci95"]
    return f"{resolvable[key]:.3f} of {resolvable['nodes']} [{low:.2f}-{high:.2f}]"
