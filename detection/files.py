"""Serving a stored frame: only as the image its bytes are, never as its name says.

A frame's name or a client's claimed type could make a browser run it as a page
from the platform's origin (stored XSS). The media type is taken from the file's
magic number; a file that is neither PNG nor JPEG is offered as a download of
opaque bytes. ``nosniff`` keeps the browser to that type, the sandbox policy keeps
anything that still slips through from running script.
"""

from __future__ import annotations

from django.http import FileResponse

from detection.imageio import sniff_image_type

SNIFF_BYTES = 16
NOT_AN_IMAGE = "application/octet-stream"


def stored_image_response(stored, download_name: str) -> FileResponse:
    """A response for a stored image file (a ``FieldFile``), typed by its content.

    ``download_name`` is ours (no extension): the extension is added from the type.
    """
    handle = stored.open("rb")
    kind = sniff_image_type(handle.read(SNIFF_BYTES))
    handle.seek(0)
    media_type, extension = kind if kind else (NOT_AN_IMAGE, "bin")
    response = FileResponse(
        handle,
        content_type=media_type,
        as_attachment=kind is None,
        filename=f"{download_name}.{extension}",
    )
    response["X-Content-Type-Options"] = "nosniff"
    response["Content-Security-Policy"] = "default-src 'none'; sandbox"
    return response
