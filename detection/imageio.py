"""A validating image loader: every way a file can fail becomes one clear ``ImageError``.

OpenCV decodes (``cv2.imdecode`` on the bytes, ``None`` means it could not); Pillow
only reads the header first, so an absurd size is refused before any pixel is
allocated; a JPEG or PNG that stops before its end marker is refused as truncated
(libjpeg would otherwise hand back a half-grey frame with only a warning).

The pipeline reads gray levels only, so its callers ask for ``gray``: a JPEG then
decodes to its own luma plane (libjpeg skips the chroma and the colour
conversion, the same weights OpenCV's BGR→gray applies), in half the time of a
colour decode, and the frame it hands over is a third the size.
"""

from __future__ import annotations

import io
from pathlib import Path

import cv2
import numpy as np
from PIL import Image, UnidentifiedImageError

MAX_FILE_BYTES = 64 * 1024 * 1024
MAX_PIXELS = 40_000_000  # 8K is 33 MP
MAX_SIDE = 16_384
MIN_SIDE = 8


class ImageError(ValueError):
    """The file is missing, unreadable or not an acceptable image."""


# The formats a frame is kept and served as: (media type, file extension) by magic number.
# Whatever else a decoder accepts is refused for keeping, so that a stored frame is
# always served as the image it is, never as what a client's filename says.
STORED_IMAGE_TYPES = (
    (b"\x89PNG\r\n\x1a\n", "image/png", "png"),
    (b"\xff\xd8\xff", "image/jpeg", "jpg"),
)


def sniff_image_type(head: bytes) -> tuple[str, str] | None:
    """``(media type, extension)`` of a PNG or JPEG from its first bytes, else None."""
    for magic, media_type, extension in STORED_IMAGE_TYPES:
        if head.startswith(magic):
            return media_type, extension
    return None


def _check_complete(data: bytes, fmt: str, name: str) -> None:
    if fmt == "JPEG" and b"\xff\xd9" not in data[-4096:]:
        raise ImageError(f"{name}: truncated JPEG (no end-of-image marker)")
    if fmt == "PNG" and b"IEND" not in data[-64:]:
        raise ImageError(f"{name}: truncated PNG (no IEND chunk)")


def decode_image(data: bytes, name: str = "image", gray: bool = False) -> np.ndarray:
    """Decode image bytes to a uint8 BGR or gray array (always gray with ``gray``),
    refusing bad or absurd input."""
    if not data:
        raise ImageError(f"{name}: empty file")
    if len(data) > MAX_FILE_BYTES:
        raise ImageError(f"{name}: {len(data)} bytes is more than the {MAX_FILE_BYTES} allowed")
    try:
        with Image.open(io.BytesIO(data)) as header:
            width, height = header.size
            fmt = header.format or ""
    except Image.DecompressionBombError:
        raise ImageError(f"{name}: image size is larger than this pipeline accepts") from None
    except (UnidentifiedImageError, OSError, ValueError) as exc:
        raise ImageError(f"{name}: not an image ({exc.__class__.__name__})") from None
    if width < MIN_SIDE or height < MIN_SIDE:
        raise ImageError(f"{name}: {width}×{height} is smaller than {MIN_SIDE}×{MIN_SIDE}")
    if width > MAX_SIDE or height > MAX_SIDE or width * height > MAX_PIXELS:
        raise ImageError(f"{name}: {width}×{height} is larger than this pipeline accepts")
    _check_complete(data, fmt, name)
    flags = cv2.IMREAD_GRAYSCALE | cv2.IMREAD_ANYDEPTH if gray else cv2.IMREAD_UNCHANGED
    array = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), flags)
    if array is None:
        raise ImageError(f"{name}: could not be decoded (corrupt or unsupported {fmt or 'format'})")
    if array.dtype == np.uint16:
        array = (array >> 8).astype(np.uint8)
    elif array.dtype != np.uint8:
        raise ImageError(f"{name}: unsupported pixel type {array.dtype}")
    if array.ndim == 3 and array.shape[2] not in (1, 3, 4):
        raise ImageError(f"{name}: unsupported channel count {array.shape[2]}")
    return array


def load_image(path: str | Path, gray: bool = False) -> np.ndarray:
    """Read and decode an image file (see :func:`decode_image`)."""
    p = Path(path)
    if not p.exists():
        raise ImageError(f"{p}: no such file")
    if not p.is_file():
        raise ImageError(f"{p}: not a regular file")
    try:
        if p.stat().st_size > MAX_FILE_BYTES:
            raise ImageError(f"{p}: file is larger than {MAX_FILE_BYTES} bytes")
        data = p.read_bytes()
    except OSError as exc:
        raise ImageError(f"{p}: cannot be read ({exc.strerror or exc})") from None
    return decode_image(data, str(p), gray)
