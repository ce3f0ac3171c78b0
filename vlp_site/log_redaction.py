"""Keep API tokens out of the logs.

Old WebSocket clients pass their token as ``?token=<key>``, and the ASGI server
logs every request's path with its query string (uvicorn: the access log for
HTTP, ``uvicorn.error`` for WebSocket handshakes). ``RedactTokens`` rewrites
``token=<key>`` to ``token=[redacted]`` in a record's message and arguments;
``install()`` puts it on the server's loggers (called by ``vlp_site.asgi``), and
the ``LOGGING`` setting on our own handler.
"""

from __future__ import annotations

import logging
import re

# token=… and access_token=… in a query string (or anything that looks like one).
_TOKEN_PARAMETER = re.compile(r"(?i)(\b(?:access_)?token=)[^&\s\"'#]+")
REDACTED = "[redacted]"

# Loggers that write request paths: uvicorn's, Daphne's (Channels' runserver) and Django's.
SERVER_LOGGERS = ("uvicorn.access", "uvicorn.error", "daphne.server", "django.channels.server", "django.server")


def redact(text: str) -> str:
    return _TOKEN_PARAMETER.sub(r"\1" + REDACTED, text)


def _redacted(value):
    return redact(value) if isinstance(value, str) else value


class RedactTokens(logging.Filter):
    """Rewrites token parameters in the record; lets every record through."""

    def filter(self, record: logging.LogRecord) -> bool:
        if isinstance(record.msg, str):
            record.msg = redact(record.msg)
        if isinstance(record.args, tuple):
            # Formatters such as uvicorn's access formatter unpack the arguments: keep their shape.
            record.args = tuple(_redacted(arg) for arg in record.args)
        elif isinstance(record.args, dict):
            record.args = {key: _redacted(value) for key, value in record.args.items()}
        return True


def install(names: tuple[str, ...] = SERVER_LOGGERS) -> None:
    """Put ``RedactTokens`` on the named loggers (once each)."""
    for name in names:
        logger = logging.getLogger(name)
        if not any(isinstance(existing, RedactTokens) for existing in logger.filters):
            logger.addFilter(RedactTokens())
