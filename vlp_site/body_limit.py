"""A limit on the size of a request body, enforced before Django reads it.

Django's ASGI handler spools a whole body to memory or disk before any view or
middleware runs, and DRF's parsers then read it with no limit of their own, so a
300 MB JSON body was accepted. This ASGI middleware answers 413 as soon as the
declared ``Content-Length`` or the bytes received pass the limit for the body's
type: uploads (``multipart/form-data``) may be as large as a frame, everything
else (JSON, forms) is small.
"""

from __future__ import annotations

import json

from django.conf import settings


class BodyTooLarge(Exception):
    pass


def _header(scope, name: bytes) -> str:
    for key, value in scope.get("headers", []):
        if key.lower() == name:
            return value.decode("latin-1")
    return ""


def body_limit(scope) -> int:
    """Bytes allowed for this request's body (``REQUEST_UPLOAD_MAX_BYTES`` or ``REQUEST_BODY_MAX_BYTES``)."""
    is_upload = _header(scope, b"content-type").lower().startswith("multipart/form-data")
    return settings.REQUEST_UPLOAD_MAX_BYTES if is_upload else settings.REQUEST_BODY_MAX_BYTES


async def _refuse(send, limit: int) -> None:
    body = json.dumps({"detail": f"The request body is larger than the {limit} bytes allowed."}).encode()
    await send(
        {
            "type": "http.response.start",
            "status": 413,
            "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())],
        }
    )
    await send({"type": "http.response.body", "body": body})


class RequestBodyLimit:
    def __init__(self, app):
        self.app = app

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        limit = body_limit(scope)
        declared = _header(scope, b"content-length")
        if declared.isdigit() and int(declared) > limit:
            await _refuse(send, limit)
            return
        received = 0

        async def limited_receive():
            nonlocal received
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > limit:
                    raise BodyTooLarge
            return message

        try:
            await self.app(scope, limited_receive, send)
        except BodyTooLarge:
            await _refuse(send, limit)
