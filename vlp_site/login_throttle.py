"""Every password sign-in is throttled by account and by client address.

The API's token endpoint, ``/accounts/login/``, ``/admin/login/`` and
``/api-auth/login/`` all end in ``django.contrib.auth.authenticate(request, …)``,
so the limit lives in the authentication backend and no path can miss it.
Failures are counted in the cache over a sliding window; past a limit the backend
refuses (without checking the password, so guessing on stops costing a hash) with
a message that says when to try again. A sign-in that succeeds clears its
account's count, not its client's.
"""

from __future__ import annotations

import time

from django.conf import settings
from django.contrib.auth.backends import ModelBackend
from django.core.cache import cache
from django.core.exceptions import ValidationError

from vlp_site.client_address import client_address


def _keys(request, username) -> list[tuple[str, int]]:
    keys = []
    if username:
        keys.append((f"login-failures:account:{str(username).casefold()[:150]}", settings.LOGIN_FAILURES_PER_ACCOUNT))
    if request is not None:
        keys.append((f"login-failures:client:{client_address(request.META)}", settings.LOGIN_FAILURES_PER_CLIENT))
    return keys


def _recent(key: str, now: float) -> list[float]:
    window = settings.LOGIN_FAILURE_WINDOW_S
    return [at for at in cache.get(key, []) if now - at < window]


def check_allowed(request, username) -> None:
    """Raise ``ValidationError`` when the account or the client has failed too often lately."""
    now = time.time()
    for key, limit in _keys(request, username):
        failures = _recent(key, now)
        if len(failures) >= limit:
            wait_s = int(settings.LOGIN_FAILURE_WINDOW_S - (now - failures[0])) + 1
            raise ValidationError(
                f"Too many failed sign-ins for this account or from this address; try again in {wait_s} s.",
                code="throttled",
            )


def record_failure(request, username) -> None:
    now = time.time()
    for key, _ in _keys(request, username):
        cache.set(key, [*_recent(key, now), now], timeout=int(settings.LOGIN_FAILURE_WINDOW_S) + 1)


def record_success(username) -> None:
    for key, _ in _keys(None, username):
        cache.delete(key)


class ThrottledModelBackend(ModelBackend):
    """Django's ``ModelBackend`` behind the sign-in limits."""

    def authenticate(self, request, username=None, password=None, **kwargs):
        if username is None:
            username = kwargs.get(self._username_field())
        check_allowed(request, username)
        user = super().authenticate(request, username=username, password=password, **kwargs)
        if user is None:
            record_failure(request, username)
        else:
            record_success(username)
        return user

    @staticmethod
    def _username_field() -> str:
        from django.contrib.auth import get_user_model

        return get_user_model().USERNAME_FIELD
