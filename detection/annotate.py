"""Draw a pipeline result on its frame: boxes, node names, fingerprints and the pose."""

from __future__ import annotations

import cv2
import numpy as np

_IDENTIFIED = (60, 200, 60)  # BGR
_UNKNOWN = (0, 190, 255)


def annotate(image: np.ndarray, result: dict) -> np.ndarray:
    """A BGR copy of ``image`` with ``result`` (the ``detect`` JSON of the frame) drawn on it."""
    canvas = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR) if image.ndim == 2 else image[..., :3].copy()
    scale = max(canvas.shape[0] / 480.0, 1.0)
    thickness = max(1, round(2 * scale))
    for detection in result.get("detections", []):
        x, y, w, h = (int(round(v)) for v in detection["bbox"])
        colour = _IDENTIFIED if detection.get("node") else _UNKNOWN
        cv2.rectangle(canvas, (x, y), (x + w, y + h), colour, thickness)
        _label(canvas, _caption(detection), (x, max(y - 6, 12)), colour, scale)
    pose = result.get("pose")
    if pose:
        text = f"pose x={pose['x']:.3f} m y={pose['y']:.3f} m yaw={np.degrees(pose['yaw']):.1f} deg"
        _label(canvas, text, (8, canvas.shape[0] - 10), (255, 255, 255), scale)
    return canvas


def _caption(detection: dict) -> str:
    parts = [detection.get("node") or "?"]
    fingerprint = detection.get("fingerprint")
    if fingerprint:
        parts.append(
            f"{fingerprint['modulation']} {fingerprint['frequency_hz']:.0f} Hz {fingerprint['duty_cycle']:.0%}"
        )
    return " ".join(parts)


def _label(canvas, text, origin, colour, scale) -> None:
    font_scale = 0.5 * scale
    # A dark outline keeps the text readable on a bright ceiling.
    cv2.putText(
        canvas, text, origin, cv2.FONT_HERSHEY_SIMPLEX, font_scale, (0, 0, 0), max(3, round(3 * scale)), cv2.LINE_AA
    )
    cv2.putText(canvas, text, origin, cv2.FONT_HERSHEY_SIMPLEX, font_scale, colour, max(1, round(scale)), cv2.LINE_AA)


def encode_png(image: np.ndarray) -> bytes:
    ok, data = cv2.imencode(".png", image)
    if not ok:  # pragma: no cover - OpenCV encodes any 8-bit BGR image
        raise ValueError("could not encode the annotated frame")
    return data.tobytes()
