"""API tokens that expire: DRF's ``Token``, refused and deleted once older than ``API_TOKEN_TTL_S``.

A token is issued by ``POST /api/v1/auth/token/`` (a fresh one when the user's
last one has expired) and revoked by ``POST /api/v1/auth/logout/``. The HTTP API
reads it from ``Authorization: Token <key>`` (``ExpiringTokenAuthentication``); the
WebSocket middleware (``vlp_site.ws_auth``) checks it with ``user_for_token``.
"""

from __future__ import annotations

import datetime as dt

from django.conf import settings
from django.db import IntegrityError, transaction
from django.utils import timezone
from django.utils.translation import gettext_lazy as _
from rest_framework import authentication, exceptions
from rest_framework.authtoken.models import Token

EXPIRED = _("Token has expired.")


def expires_at(token: Token) -> dt.datetime:
    """When the token stops being accepted."""
    return token.created + dt.timedelta(seconds=settings.API_TOKEN_TTL_S)


def has_expired(token: Token, now: dt.datetime | None = None) -> bool:
    return (now or timezone.now()) >= expires_at(token)


def issue_token(user) -> Token:
    """The user's token; a new one when there is none or the last one has expired."""
    for _attempt in range(2):
        token = Token.objects.filter(user=user).first()
        if token is not None and not has_expired(token):
            return token
        try:
            with transaction.atomic():
                if token is not None:
                    token.delete()
                return Token.objects.create(user=user)
        except IntegrityError:  # another request issued one at the same moment: take that
            continue
    return Token.objects.get(user=user)


def user_for_token(key: str):
    """The active user whose unexpired token ``key`` is, or None; an expired token is deleted."""
    token = Token.objects.select_related("user").filter(key=key).first()
    if token is None or not token.user.is_active:
        return None
    if has_expired(token):
        token.delete()
        return None
    return token.user


class ExpiringTokenAuthentication(authentication.TokenAuthentication):
    """DRF's ``Authorization: Token <key>``; a token older than ``API_TOKEN_TTL_S`` is
    refused (401 "Token has expired.") and deleted."""

    def authenticate_credentials(self, key):
        user, token = super().authenticate_credentials(key)
        if has_expired(token):
            token.delete()
            raise exceptions.AuthenticationFailed(EXPIRED)
        return user, token
