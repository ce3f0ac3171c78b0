"""Cross-cutting pieces of the REST API: error format and the auth-token endpoint."""

from __future__ import annotations

from django.core.exceptions import ValidationError as DjangoValidationError
from rest_framework.authtoken.views import ObtainAuthToken
from rest_framework.decorators import api_view, authentication_classes, permission_classes, schema
from rest_framework.exceptions import NotFound, ValidationError
from rest_framework.permissions import AllowAny
from rest_framework.settings import api_settings
from rest_framework.throttling import ScopedRateThrottle
from rest_framework.views import exception_handler as drf_exception_handler

from vlp_site.client_address import client_address


def exception_handler(exc, context):
    """DRF's handler, plus Django's ``ValidationError`` as field-level 400s.

    Services raise Django's ``ValidationError`` (``configs``' ``PlanningError`` is
    one) so they stay usable outside the API; here it becomes the same JSON as
    serializer errors: ``{"field": ["message", …]}``.
    """
    if isinstance(exc, DjangoValidationError):
        exc = ValidationError(exc.message_dict if hasattr(exc, "error_dict") else {"non_field_errors": exc.messages})
    return drf_exception_handler(exc, context)


class ClientAddressThrottle(ScopedRateThrottle):
    """DRF's scoped throttle, keyed by the client address as ``TRUSTED_PROXIES`` allows reading it."""

    def get_ident(self, request):
        return client_address(request.META)


class ObtainTokenView(ObtainAuthToken):
    """Exchange a username and password for an API token (throttled per client address; failed
    sign-ins are limited per account and client by ``vlp_site.login_throttle``)."""

    throttle_classes = [ClientAddressThrottle]
    parser_classes = api_settings.DEFAULT_PARSER_CLASSES  # DRF's view names its own, ours refuse more
    throttle_scope = "auth"


@api_view(["GET", "POST", "PUT", "PATCH", "DELETE", "HEAD", "OPTIONS"])
@permission_classes([AllowAny])
@authentication_classes([])
@schema(None)
def api_not_found(request):
    """Any path below ``/api/v1/`` that no endpoint has."""
    raise NotFound("No API endpoint at this path.")
