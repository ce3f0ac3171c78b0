"""WebSocket authentication by API token, for clients that have no session cookie.

Browsers authenticate WebSockets with their session cookie (Channels'
``AuthMiddlewareStack``), and such a socket must come from an allowed ``Origin``.
Other clients present their API token, preferably as a subprotocol — the one part
of the handshake the browser WebSocket API lets a page set::

    new WebSocket(url, ["vlp.token", key])      // Sec-WebSocket-Protocol: vlp.token, <key>

and the server answers with the subprotocol ``vlp.token``. ``?token=<key>`` is
still accepted, for older clients; the server's logs never show it (see
``vlp_site.log_redaction``). A socket authenticated by a valid, unexpired token
is accepted without an ``Origin`` header (native clients send none); one that
sends an ``Origin`` must still send an allowed one.
"""

from __future__ import annotations

from urllib.parse import parse_qsl, urlencode

from channels.db import database_sync_to_async
from channels.middleware import BaseMiddleware
from channels.security.websocket import AllowedHostsOriginValidator

SUBPROTOCOL = "vlp.token"


@database_sync_to_async
def _user_for_token(key: str):
    from vlp_site.authentication import user_for_token

    return user_for_token(key)


def _key_from_subprotocols(subprotocols: list[str]) -> tuple[str | None, list[str]]:
    """The key offered after ``vlp.token`` and the subprotocols without it."""
    if SUBPROTOCOL in subprotocols:
        at = subprotocols.index(SUBPROTOCOL)
        if at + 1 < len(subprotocols):
            return subprotocols[at + 1], subprotocols[: at + 1] + subprotocols[at + 2 :]
    return None, subprotocols


def _key_from_query(query_string: bytes) -> tuple[str | None, bytes]:
    """The ``token`` parameter and the query string without it."""
    pairs = parse_qsl(query_string.decode("latin-1"), keep_blank_values=True)
    keys = [value for name, value in pairs if name == "token"]
    if not keys:
        return None, query_string
    rest = [(name, value) for name, value in pairs if name != "token"]
    return keys[0], urlencode(rest).encode("latin-1")


class TokenAuthMiddleware(BaseMiddleware):
    """Sets ``scope["user"]`` from the API token of the handshake, if it is valid.

    Inside ``AuthMiddlewareStack``: a valid token takes the place of the session's
    user. The key is removed from the scope (subprotocols and query string) the
    application sees; ``scope["token_authenticated"]`` says whether it was valid.
    """

    async def __call__(self, scope, receive, send):
        offered = list(scope.get("subprotocols") or [])
        key, subprotocols = _key_from_subprotocols(offered)
        query_key, query_string = _key_from_query(scope.get("query_string", b""))
        scope = dict(scope, subprotocols=subprotocols, query_string=query_string, token_authenticated=False)
        key = key or query_key
        if key:
            user = await _user_for_token(key)
            if user is not None:
                scope.update(user=user, token_authenticated=True)
        if SUBPROTOCOL in offered:
            send = _answering_with_subprotocol(send)
        return await super().__call__(scope, receive, send)


def _answering_with_subprotocol(send):
    # A client that offered subprotocols only takes a handshake that picks one of them.
    async def answer(message):
        if message["type"] == "websocket.accept" and not message.get("subprotocol"):
            message = {**message, "subprotocol": SUBPROTOCOL}
        await send(message)

    return answer


class OriginValidatorUnlessToken:
    """``AllowedHostsOriginValidator``, except that a token-authenticated socket may send no ``Origin``.

    Cookies go with every request a browser makes, whichever page asks, so a
    session-authenticated socket must come from one of our origins. A token is
    not sent by the browser on its own: a client that presents one is not a page
    riding on someone's cookie, and a native client has no origin to send.
    """

    def __init__(self, application):
        self.application = application
        self.validated = AllowedHostsOriginValidator(application)

    async def __call__(self, scope, receive, send):
        has_origin = any(name == b"origin" for name, _ in scope.get("headers", []))
        if scope.get("token_authenticated") and not has_origin:
            return await self.application(scope, receive, send)
        return await self.validated(scope, receive, send)
