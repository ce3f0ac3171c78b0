"""Serving a stored frame: only as the image its bytes are, never as its name says.

A frame's name or a client's claimed type could make a browser run it as a page
from the platform's origin (stored XSS). The media type is taken from the file's
magic number; a file that is neither PNG nor JPEG is offered as a download of
opaque bytes. ``nosniff`` keeps the browser to that type, the sandbox policy keeps
anything that still slips through from running script.
"""

from __future__ import annotations

from django.http import HttpResponse
from django.utils.http import content_disposition_header

from detection.imageio import sniff_image_type

NOT_AN_IMAGE = "application/octet-stream"


def stored_image_response(stored, download_name: str) -> HttpResponse:
    """A response for a stored image file (a ``FieldFile``), typed by its content; for the
    API and the admin alike.

    ``download_name`` is ours (no extension): the extension is added from the type. The
    file is read whole (a frame is at most the upload limit): a streamed file makes the
    ASGI handler warn that it consumes a synchronous iterator.
    """
    with stored.open("rb") as handle:
        data = handle.read()
    kind = sniff_image_type(data)
    media_type, extension = kind if kind else (NOT_AN_IMAGE, "bin")
    response = HttpResponse(data, content_type=media_type)
    response["Content-Disposition"] = content_disposition_header(kind is None, f"{download_name}.{extension}")
    response["X-Content-Type-Options"] = "nosniff"
    response["Content-Security-Policy"] = "default-src 'none'; sandbox"
    return response
