"""ASGI entry point: Django for HTTP, Channels for WebSockets (the live trace)."""

import os

from django.core.asgi import get_asgi_application

os.environ.setdefault("DJANGO_SETTINGS_MODULE", "vlp_site.settings")
# Django must be set up (get_asgi_application does it) before anything imports models.
django_asgi_app = get_asgi_application()

from channels.auth import AuthMiddlewareStack  # noqa: E402
from channels.routing import ProtocolTypeRouter, URLRouter  # noqa: E402
from django.urls import re_path  # noqa: E402

from nodes.sockets.routing import websocket_urlpatterns  # noqa: E402
from vlp_site import log_redaction  # noqa: E402
from vlp_site.body_limit import RequestBodyLimit  # noqa: E402
from vlp_site.sockets import NotFoundConsumer  # noqa: E402
from vlp_site.ws_auth import OriginValidatorUnlessToken, TokenAuthMiddleware  # noqa: E402

# The server logs every path with its query string: no ?token= in them.
log_redaction.install()

# Any other path is closed with 4404 rather than raising in the router.
websocket_routes = [*websocket_urlpatterns, re_path(r"", NotFoundConsumer.as_asgi())]

application = ProtocolTypeRouter(
    {
        "http": RequestBodyLimit(django_asgi_app),
        # The session's user, replaced by the token's when the handshake has a valid one;
        # then the Origin check (waived for a token-authenticated socket with no Origin).
        "websocket": AuthMiddlewareStack(
            TokenAuthMiddleware(OriginValidatorUnlessToken(URLRouter(websocket_routes)))
        ),
    }
)
