"""A WebSocket keeps the rights of its user only while the user keeps them.

Every testbed socket joins its user's access group when it connects. Whenever a
membership of that user is added, changed or removed, or the user is changed
(deactivated, made or unmade staff) or deleted, the group hears ``access.changed``
once the change commits, and every socket of that user checks its rights again,
from the database, and closes itself if they are gone. Sockets that act on the
user's behalf (the MQTT console) check before every action as well.
"""

from __future__ import annotations

import logging

from channels.db import database_sync_to_async
from channels.generic.websocket import AsyncJsonWebsocketConsumer
from channels.layers import get_channel_layer
from django.contrib.auth import get_user_model
from django.db import transaction
from django.db.models.signals import post_delete, post_save

from nodes.access import has_role, visible_testbeds
from nodes.models import Membership, Testbed
from vlp_site.trace.push import group_send

logger = logging.getLogger("vlp.sockets")

# Close codes in the 4000–4999 range are ours; browsers show them to the page.
CLOSE_NOT_ALLOWED = 4403


def access_group(user_id: int) -> str:
    return f"access.user.{user_id}"


def notify_access_changed(user_id: int) -> None:
    """Tell the user's open sockets, once the current transaction commits, to check their rights."""

    def send():
        layer = get_channel_layer()
        if layer is not None:
            group_send(
                layer,
                access_group(user_id),
                {"type": "access.changed"},
                on_error=lambda exc: logger.warning("could not tell user %s's sockets: %s", user_id, exc),
            )

    transaction.on_commit(send)


def _membership_changed(sender, instance, **kwargs):
    notify_access_changed(instance.user_id)


def _user_changed(sender, instance, **kwargs):
    notify_access_changed(instance.pk)


def connect_signals() -> None:
    post_save.connect(_membership_changed, sender=Membership, dispatch_uid="sockets-membership-saved")
    post_delete.connect(_membership_changed, sender=Membership, dispatch_uid="sockets-membership-deleted")
    user_model = get_user_model()
    post_save.connect(_user_changed, sender=user_model, dispatch_uid="sockets-user-saved")
    post_delete.connect(_user_changed, sender=user_model, dispatch_uid="sockets-user-deleted")


def testbed_for(user, slug: str, role: str) -> Testbed | None:
    """The testbed if ``user`` (read again from the database) may still use it with ``role``."""
    if user is None or not getattr(user, "is_authenticated", False):
        return None
    fresh = get_user_model().objects.filter(pk=user.pk, is_active=True).first()
    if fresh is None:
        return None
    testbed = visible_testbeds(fresh).filter(slug=slug).first()
    if testbed is None or not has_role(fresh, testbed, role):
        return None
    return testbed


class TestbedSocket(AsyncJsonWebsocketConsumer):
    """A socket of one testbed (``url_route`` ``slug``) that needs ``required_role`` there."""

    required_role: str = ""
    testbed: Testbed | None = None
    access_group_name: str | None = None
    closing = False  # set once the socket is being closed: nothing more goes out on it

    async def accept_if_allowed(self) -> bool:
        """Look the testbed up for the socket's user; join the user's access group and accept,
        or close with ``CLOSE_NOT_ALLOWED`` (without telling whether the testbed exists)."""
        self.user = self.scope.get("user")
        self.testbed = await self.allowed_testbed()
        if self.testbed is None:
            await self.close(code=CLOSE_NOT_ALLOWED)
            return False
        self.access_group_name = access_group(self.user.pk)
        await self.channel_layer.group_add(self.access_group_name, self.channel_name)
        await self.accept()
        return True

    async def allowed_testbed(self) -> Testbed | None:
        slug = self.scope["url_route"]["kwargs"]["slug"]
        return await database_sync_to_async(testbed_for)(self.user, slug, self.required_role)

    async def still_allowed(self) -> bool:
        """Check again; on a loss of rights, close the socket and answer False."""
        if await self.allowed_testbed() is not None:
            return True
        await self.close(code=CLOSE_NOT_ALLOWED)
        return False

    async def receive(self, text_data=None, bytes_data=None, **kwargs):
        # A frame that is not JSON text is the client's error, answered; it must not end the socket.
        if text_data is None:
            await self.send_json({"type": "error", "message": "send JSON in text frames"})
            return
        try:
            content = await self.decode_json(text_data)
        except (ValueError, RecursionError):
            await self.send_json({"type": "error", "message": "not valid JSON"})
            return
        await self.receive_json(content, **kwargs)

    async def access_changed(self, message):
        await self.still_allowed()

    async def close(self, code=None, reason=None):
        self.closing = True
        await super().close(code=code, reason=reason)

    async def send_json(self, content, close=False):
        if self.closing:
            return
        try:
            await super().send_json(content, close=close)
        except (OSError, RuntimeError) as exc:
            # The browser left (a page change closes its socket) while an event for it was
            # already on its way: the server refuses the send (uvicorn: RuntimeError, ASGI's
            # newer servers: an OSError). Nothing is lost but that frame; the socket is done.
            self.closing = True
            logger.debug("socket %s closed before a send: %s", self.channel_name, exc)

    async def disconnect(self, code):
        if self.access_group_name:
            await self.channel_layer.group_discard(self.access_group_name, self.channel_name)
