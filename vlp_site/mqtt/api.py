"""``GET /api/v1/broker/``: the platform's MQTT broker connection, as the listener sees it."""

from __future__ import annotations

from django.conf import settings
from drf_spectacular.utils import extend_schema, inline_serializer
from rest_framework import serializers
from rest_framework.permissions import BasePermission
from rest_framework.response import Response
from rest_framework.views import APIView

from vlp_site.mqtt import status

_LISTENER_FIELDS = {
    "client_id": serializers.CharField(required=False, help_text="Staff only."),
    "running": serializers.BooleanField(),
    "state": serializers.CharField(help_text="connected, disconnected, stopped or not running"),
    "since": serializers.DateTimeField(allow_null=True),
    "detail": serializers.CharField(),
    "heartbeat_at": serializers.DateTimeField(allow_null=True),
    "host": serializers.CharField(required=False, help_text="Staff only."),
    "pid": serializers.IntegerField(required=False, allow_null=True, help_text="Staff only."),
}


class MemberOfATestbed(BasePermission):
    message = "Only members of a testbed see the platform's broker connection."

    def has_permission(self, request, view):
        return status.visible_to(request.user)


class BrokerView(APIView):
    """Whether the platform is connected to its MQTT broker, and since when.

    ``state`` is ``connected`` when a running listener holds a connection,
    ``disconnected`` when listeners run but none is connected (``since`` then says
    since when), and ``no listener`` when none has reported for a while. Members of
    a testbed see that; staff also see where each listener runs and the broker's URL.
    """

    permission_classes = [MemberOfATestbed]

    @extend_schema(
        responses=inline_serializer(
            "Broker",
            {
                "url": serializers.CharField(help_text="The broker's address without credentials (staff; else '')."),
                "network_server": serializers.CharField(),
                "state": serializers.CharField(),
                "since": serializers.DateTimeField(allow_null=True),
                "listeners": inline_serializer("BrokerListener", _LISTENER_FIELDS, many=True),
            },
        )
    )
    def get(self, request):
        return Response({"network_server": settings.NETWORK_SERVER, **status.summary(staff=request.user.is_staff)})
