"""ASGI entry point: Django for HTTP, Channels for WebSockets (the live trace)."""

import os

import django

os.environ.setdefault("DJANGO_SETTINGS_MODULE", "vlp_site.settings")
# Django must be set up before anything imports models.
django.setup(set_prefix=False)

from vlp_site.asgi_handler import SyncChainASGIHandler  # noqa: E402

django_asgi_app = SyncChainASGIHandler()

from channels.auth import AuthMiddlewareStack  # noqa: E402
from channels.routing import ProtocolTypeRouter, URLRouter  # noqa: E402
from channels.security.websocket import AllowedHostsOriginValidator  # noqa: E402
from django.urls import re_path  # noqa: E402

from nodes.sockets.routing import websocket_urlpatterns  # noqa: E402
from vlp_site.body_limit import RequestBodyLimit  # noqa: E402
from vlp_site.sockets import NotFoundConsumer  # noqa: E402
from vlp_site.ws_auth import TokenAuthMiddleware  # noqa: E402

# Any other path is closed with 4404 rather than raising in the router.
websocket_routes = [*websocket_urlpatterns, re_path(r"", NotFoundConsumer.as_asgi())]

application = ProtocolTypeRouter(
    {
        "http": RequestBodyLimit(django_asgi_app),
        "websocket": AllowedHostsOriginValidator(
            AuthMiddlewareStack(TokenAuthMiddleware(URLRouter(websocket_routes)))
        ),
    }
)
