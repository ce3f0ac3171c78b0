"""The API's JSON parser: DRF's, refusing what it would let through to a 500.

DRF's parser turns malformed JSON into a 400 but not JSON nested deeper than
Python's recursion limit (``RecursionError``), nor text holding a lone surrogate
(``"\\ud800"`` decodes, then fails when the database or a response encodes it).
"""

from __future__ import annotations

import json

from rest_framework import parsers
from rest_framework.exceptions import ParseError


class JSONParser(parsers.JSONParser):
    def parse(self, stream, media_type=None, parser_context=None):
        try:
            data = super().parse(stream, media_type, parser_context)
        except RecursionError:
            raise ParseError("JSON parse error - nested too deeply.") from None
        try:
            # Encodes a lone surrogate only by failing; a valid pair was joined by the decoder.
            json.dumps(data, ensure_ascii=False).encode("utf-8")
        except UnicodeEncodeError:
            raise ParseError("JSON parse error - text holds a lone surrogate (not valid Unicode).") from None
        except RecursionError:  # pragma: no cover - parsed, so not deeper than the decoder allowed
            raise ParseError("JSON parse error - nested too deeply.") from None
        return data
