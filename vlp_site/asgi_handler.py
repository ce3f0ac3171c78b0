"""Django's HTTP handler for ASGI, with the middleware run as one synchronous chain.

Django's own ``ASGIHandler`` runs the middleware in async mode: each middleware that
can be both (all of Django's) calls its ``process_request`` and ``process_response``
through ``sync_to_async``, and the sync-only WhiteNoise in between switches back with
``async_to_sync`` — about fifteen hops between the event loop and the request's
thread for one request, each waiting for the other thread to get the GIL. Our views
are all synchronous, so the whole chain runs in the request's thread in one hop, as
under WSGI. An async view still works (Django calls it through ``async_to_sync``).
"""

from __future__ import annotations

from asgiref.sync import sync_to_async
from django.core.handlers.asgi import ASGIHandler


class SyncChainASGIHandler(ASGIHandler):
    def load_middleware(self, is_async=False):
        super().load_middleware(is_async=False)

    async def get_response_async(self, request):
        # BaseHandler.get_response: the urlconf, the chain, the request's closers, error logging.
        return await sync_to_async(self.get_response, thread_sensitive=True)(request)
