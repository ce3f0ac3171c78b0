"""Cross-cutting pieces of the REST API: error format, the auth-token endpoints, the API's 404."""

from __future__ import annotations

from django.core.exceptions import ValidationError as DjangoValidationError
from drf_spectacular.utils import extend_schema
from rest_framework import serializers, status
from rest_framework.authtoken.views import ObtainAuthToken
from rest_framework.decorators import api_view, authentication_classes, permission_classes, schema
from rest_framework.exceptions import NotFound, ValidationError
from rest_framework.permissions import AllowAny, IsAuthenticated
from rest_framework.response import Response
from rest_framework.settings import api_settings
from rest_framework.throttling import ScopedRateThrottle
from rest_framework.views import APIView
from rest_framework.views import exception_handler as drf_exception_handler

from vlp_site.authentication import ExpiringTokenAuthentication, expires_at, issue_token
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


class IssuedTokenSerializer(serializers.Serializer):
    token = serializers.CharField(help_text="Send it as `Authorization: Token <token>`.")
    expires_at = serializers.DateTimeField(help_text="After this the token is refused; ask for a new one.")


class ObtainTokenView(ObtainAuthToken):
    """Exchange a username and password for an API token (throttled per client address; failed
    sign-ins are limited per account and client by ``vlp_site.login_throttle``).

    The user's current token is returned until it expires (``API_TOKEN_TTL_S``);
    then, or after a logout, a new one is issued.
    """

    throttle_classes = [ClientAddressThrottle]
    throttle_scope = "auth"
    parser_classes = api_settings.DEFAULT_PARSER_CLASSES  # DRF's view names its own, ours refuse more

    @extend_schema(responses={200: IssuedTokenSerializer})
    def post(self, request, *args, **kwargs):
        incoming = self.get_serializer(data=request.data)
        incoming.is_valid(raise_exception=True)
        token = issue_token(incoming.validated_data["user"])
        return Response(IssuedTokenSerializer({"token": token.key, "expires_at": expires_at(token)}).data)


class LogoutView(APIView):
    """Revoke the API token the request is authenticated with (the mobile client's logout)."""

    authentication_classes = [ExpiringTokenAuthentication]
    permission_classes = [IsAuthenticated]

    @extend_schema(request=None, responses={204: None})
    def post(self, request, *args, **kwargs):
        request.auth.delete()
        return Response(status=status.HTTP_204_NO_CONTENT)


@api_view(["GET", "POST", "PUT", "PATCH", "DELETE", "HEAD", "OPTIONS"])
@permission_classes([AllowAny])
@authentication_classes([])
@schema(None)
def api_not_found(request):
    """Any path below ``/api/v1/`` that no endpoint has."""
    raise NotFound("No API endpoint at this path.")
