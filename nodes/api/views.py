from contextlib import contextmanager

from django.core.exceptions import ValidationError
from django.db.models import Count, OuterRef, Subquery
from django.http import Http404
from django.shortcuts import get_object_or_404
from django_filters.rest_framework import DjangoFilterBackend
from drf_spectacular.utils import OpenApiParameter, extend_schema
from rest_framework import viewsets
from rest_framework.exceptions import APIException, PermissionDenied
from rest_framework.filters import OrderingFilter
from rest_framework.permissions import SAFE_METHODS, BasePermission
from rest_framework.response import Response

from nodes import services
from nodes.access import has_role, visible_testbeds
from nodes.api.filters import NodeFilter, NodeSearchFilter
from nodes.api.permissions import TestbedRolePermission
from nodes.api.serializers import (
    MemberSerializer,
    MemberUpdateSerializer,
    NodeCreateSerializer,
    NodeSerializer,
    NodeUpdateSerializer,
    TestbedSerializer,
)
from nodes.choices import Role
from nodes.eui import normalize_eui
from nodes.models import Membership, Node, Testbed
from nodes.network_servers import NetworkServerUnavailable


class TestbedPermission(BasePermission):
    """Members read; managers change; only staff create or delete testbeds."""

    def has_permission(self, request, view):
        if not (request.user and request.user.is_authenticated):
            return False
        return request.method != "POST" or request.user.is_staff

    def has_object_permission(self, request, view, obj):
        if request.method in SAFE_METHODS:
            return True
        if request.method == "DELETE":
            return request.user.is_staff
        return has_role(request.user, obj, Role.MANAGER)


class TestbedViewSet(viewsets.ModelViewSet):
    """Testbeds you are a member of (staff: all)."""

    serializer_class = TestbedSerializer
    permission_classes = [TestbedPermission]
    lookup_field = "slug"
    search_fields = ["name", "slug"]
    ordering_fields = ["name", "created_at"]

    def get_queryset(self):
        if getattr(self, "swagger_fake_view", False):
            return Testbed.objects.none()
        user = self.request.user
        role = Membership.objects.filter(testbed=OuterRef("pk"), user=user).values("role")[:1]
        return (
            visible_testbeds(user)
            .annotate(my_role=Subquery(role), node_count=Count("nodes", distinct=True))
            .order_by("name", "pk")
        )

    def perform_create(self, serializer):
        testbed = serializer.save()
        services.set_membership(testbed=testbed, member=self.request.user, role=Role.MANAGER, user=self.request.user)
        # What a listed testbed carries (the list's annotations), so the answer reads like a GET.
        testbed.my_role, testbed.node_count = Role.MANAGER, 0

    def perform_destroy(self, instance):
        if instance.nodes.exists():
            raise ValidationError({"nodes": ["Delete or move the testbed's nodes first."]})
        instance.delete()


class MemberViewSet(viewsets.ModelViewSet):
    """Members of one testbed; managers add, change and remove them."""

    serializer_class = MemberSerializer
    permission_classes = [TestbedRolePermission]
    write_role = Role.MANAGER
    lookup_field = "user__username"
    lookup_url_kwarg = "username"
    lookup_value_regex = r"[\w.@+-]+"
    http_method_names = ["get", "post", "patch", "put", "delete", "head", "options"]

    def get_testbed(self):
        if not hasattr(self, "_testbed"):
            self._testbed = get_object_or_404(visible_testbeds(self.request.user), slug=self.kwargs["testbed_slug"])
        return self._testbed

    def get_queryset(self):
        if getattr(self, "swagger_fake_view", False):
            return Membership.objects.none()
        return (
            Membership.objects.filter(testbed=self.get_testbed())
            .select_related("user")
            .order_by("user__username", "pk")
        )

    def get_serializer_class(self):
        if self.action in ("update", "partial_update"):
            return MemberUpdateSerializer
        return MemberSerializer

    def perform_create(self, serializer):
        testbed = self.get_testbed()
        if not has_role(self.request.user, testbed, Role.MANAGER):
            raise PermissionDenied("Only the testbed's managers add members.")
        serializer.instance = services.add_member(
            testbed=testbed,
            member=serializer.validated_data["user"],
            role=serializer.validated_data["role"],
            user=self.request.user,
        )

    @extend_schema(request=MemberUpdateSerializer, responses=MemberSerializer)
    def update(self, request, *args, partial=False, **kwargs):
        membership = self.get_object()
        incoming = MemberUpdateSerializer(data=request.data, partial=partial)
        incoming.is_valid(raise_exception=True)
        role = incoming.validated_data.get("role", membership.role)
        membership = services.set_membership(
            testbed=membership.testbed, member=membership.user, role=role, user=request.user
        )
        return self._response(membership)

    @extend_schema(request=MemberUpdateSerializer, responses=MemberSerializer)
    def partial_update(self, request, *args, **kwargs):
        return self.update(request, *args, partial=True, **kwargs)

    def perform_destroy(self, instance):
        services.remove_membership(instance, user=self.request.user)

    def _response(self, membership):
        return Response(MemberSerializer(membership, context=self.get_serializer_context()).data)


class NodeViewSet(viewsets.ModelViewSet):
    """Nodes of the testbeds you are a member of, addressed by DevEUI."""

    serializer_class = NodeSerializer
    permission_classes = [TestbedRolePermission]
    write_role = Role.MANAGER
    filterset_class = NodeFilter
    filter_backends = [DjangoFilterBackend, NodeSearchFilter, OrderingFilter]
    search_fields = ["name", "dev_eui"]
    ordering_fields = ["name", "dev_eui", "created_at", "last_seen_at"]
    lookup_field = "dev_eui"
    lookup_value_regex = r"[0-9A-Fa-f:\-]{16,23}"

    def get_queryset(self):
        nodes = (
            Node.objects.filter(testbed__in=visible_testbeds(self.request.user))
            .select_related("testbed", "created_by")
            .order_by("testbed__name", "name", "pk")
        )
        # A retired node is out of the list unless asked for (?retired=true); its own page stays.
        if self.action == "list" and "retired" not in self.request.query_params:
            nodes = nodes.filter(retired_at__isnull=True)
        return nodes

    def get_serializer_class(self):
        if self.action in ("update", "partial_update"):
            return NodeUpdateSerializer
        if self.action == "create":
            return NodeCreateSerializer
        return NodeSerializer

    def get_object(self):
        try:
            self.kwargs[self.lookup_field] = normalize_eui(self.kwargs[self.lookup_field])
        except ValidationError:
            raise Http404 from None
        return super().get_object()

    def perform_create(self, serializer):
        testbed = serializer.validated_data.pop("testbed")
        if not has_role(self.request.user, testbed, self.write_role):
            raise PermissionDenied("Only the testbed's managers add nodes.")
        data = dict(serializer.validated_data)
        create, app_key = data.pop("create_in_network_server", False), data.pop("app_key", None)
        with network_server_errors():
            if create:
                serializer.instance = services.create_node(
                    testbed=testbed, user=self.request.user, app_key=app_key, **data
                )
            else:
                serializer.instance = services.add_node(testbed=testbed, user=self.request.user, **data)

    def perform_update(self, serializer):
        if serializer.instance.retired_at is not None:
            raise ValidationError({"retired_at": [services.RETIRED_NODE_UNCHANGED]})
        serializer.instance = services.update_node(
            serializer.instance, user=self.request.user, **serializer.validated_data
        )

    @extend_schema(
        parameters=[
            OpenApiParameter(
                "purge",
                bool,
                description="true: erase the node and its configuration history for good. "
                "Without it the node is retired: out of the network server and every list, its history kept.",
            )
        ],
        responses={204: None},
    )
    def destroy(self, request, *args, **kwargs):
        return super().destroy(request, *args, **kwargs)

    def perform_destroy(self, instance):
        purge = self.request.query_params.get("purge", "false").lower()
        if purge not in ("true", "false"):
            raise ValidationError({"purge": ["Enter true or false."]})
        with network_server_errors():
            if purge == "true":
                services.purge_node(instance, user=self.request.user)
            else:
                services.retire_node(instance, user=self.request.user)


class NetworkServerUnavailableError(APIException):
    status_code = 503
    default_detail = "The network server could not be reached; nothing was changed."
    default_code = "network_server_unavailable"


@contextmanager
def network_server_errors():
    """A network server that cannot be reached is a 503 with its reason (refusals are 400s already)."""
    try:
        yield
    except NetworkServerUnavailable as exc:
        raise NetworkServerUnavailableError({"network_server": [str(exc)]}) from None
