"""A self-contained HTML report of an evaluation: the figures side by side, then a
crop of every miss (green: the node that was not found) and every false alarm
(red: what was reported where there is no node), per detector."""

from __future__ import annotations

import base64
import html
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np

from detection.evaluation import DetectorScore

MISS = (60, 200, 60)
FALSE_ALARM = (40, 40, 230)
MAX_CROPS = 400  # per detector and kind; the table still counts every one


def _crop(image: np.ndarray, box, colour) -> str:
    """A PNG data URI of the neighbourhood of ``box`` with the box drawn."""
    if image.ndim == 2:
        image = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    h, w = image.shape[:2]
    x, y, bw, bh = box
    pad = max(12.0, 0.6 * max(bw, bh))
    x0, y0 = int(max(0, x - pad)), int(max(0, y - pad))
    x1, y1 = int(min(w, x + bw + pad)), int(min(h, y + bh + pad))
    crop = image[y0:y1, x0:x1].copy()
    scale = max(1.0, 96.0 / max(1, max(crop.shape[:2])))
    if scale > 1:
        crop = cv2.resize(crop, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
    p0 = (int((x - x0) * scale), int((y - y0) * scale))
    p1 = (int((x + bw - x0) * scale), int((y + bh - y0) * scale))
    cv2.rectangle(crop, p0, p1, colour, 1)
    ok, buf = cv2.imencode(".png", crop)
    return "data:image/png;base64," + base64.b64encode(buf.tobytes()).decode() if ok else ""


def _pair(loc: dict, key: str) -> str:
    return f"{loc[key + '_median']} / {loc[key + '_p95']}"


def _row(label: str, values: list) -> str:
    cells = "".join(f"<td>{html.escape('—' if v is None else str(v))}</td>" for v in values)
    return f"<tr><th>{html.escape(label)}</th>{cells}</tr>"


def write_report(
    path: str | Path,
    scores: dict[str, DetectorScore],
    load: Callable[[str], np.ndarray],
    title: str = "Detection evaluation",
) -> Path:
    """Write the HTML report; ``load(frame_id)`` returns a frame's pixels for the crops."""
    out = Path(path)
    sums = {name: s.summary() for name, s in scores.items()}
    names = list(sums)
    rows = [
        ("frames", [sums[n]["frames"] for n in names]),
        ("ground-truth nodes", [sums[n]["ground_truth"] for n in names]),
        ("precision", [sums[n]["precision"] for n in names]),
        ("recall", [sums[n]["recall"] for n in names]),
        ("F1", [sums[n]["f1"] for n in names]),
        ("misses / false alarms", [f"{sums[n]['fn']} / {sums[n]['fp']}" for n in names]),
        (
            "identified correct / wrong / unknown",
            ["{correct} / {wrong} / {unknown}".format(**sums[n]["identification"]) for n in names],
        ),
        ("position error median / p95 (m)", [_pair(sums[n]["localisation"], "position_error_m") for n in names]),
        ("yaw error median / p95 (°)", [_pair(sums[n]["localisation"], "yaw_error_deg") for n in names]),
        ("frames with a pose", [sums[n]["localisation"]["frames_with_pose"] for n in names]),
        ("ms per frame (median)", [sums[n]["ms_per_frame_median"] for n in names]),
    ]
    sizes = sorted({size for n in names for size in sums[n]["ms_per_frame_median_by_size"]})
    rows += [
        (
            f"ms per {size} frame (median: fastest run / first run)",
            [
                f"{sums[n]['ms_per_frame_median_by_size'].get(size, '-')}"
                f" / {sums[n]['ms_per_frame_median_first_run_by_size'].get(size, '-')}"
                for n in names
            ],
        )
        for size in sizes
    ]
    parts = [
        "<!doctype html><meta charset=utf-8>",
        f"<title>{html.escape(title)}</title>",
        "<style>body{font:14px sans-serif;margin:2em}table{border-collapse:collapse}"
        "td,th{border:1px solid #ccc;padding:4px 8px;text-align:left}"
        "figure{display:inline-block;margin:4px;text-align:center;font-size:11px}"
        "img{image-rendering:pixelated;border:1px solid #888}</style>",
        f"<h1>{html.escape(title)}</h1>",
        "<table><tr><th></th>" + "".join(f"<th>{html.escape(n)}</th>" for n in names) + "</tr>",
        *(_row(label, values) for label, values in rows),
        "</table>",
    ]
    cache: dict[str, np.ndarray] = {}

    def pixels(frame_id: str) -> np.ndarray:
        if frame_id not in cache:
            if len(cache) > 64:
                cache.clear()
            cache[frame_id] = load(frame_id)
        return cache[frame_id]

    for name, score in scores.items():
        for kind, key, colour in (("Misses", "misses", MISS), ("False alarms", "false_alarms", FALSE_ALARM)):
            items = [(f["frame"], item) for f in score.failures for item in f[key]]
            parts.append(f"<h2>{html.escape(name)}: {kind} ({len(items)})</h2>")
            for frame_id, item in items[:MAX_CROPS]:
                uri = _crop(pixels(frame_id), item["bbox"], colour)
                label = item.get("name") or f"score {item.get('score', 0):.2f}"
                parts.append(
                    f'<figure><img src="{uri}"><figcaption>{html.escape(frame_id)}<br>'
                    f"{html.escape(str(label))}</figcaption></figure>"
                )
            if len(items) > MAX_CROPS:
                parts.append(f"<p>… and {len(items) - MAX_CROPS} more.</p>")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(parts), encoding="utf-8")
    return out
