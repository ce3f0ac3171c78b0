from django.core.exceptions import ValidationError
from django.db.models import Prefetch
from django.http import Http404
from django.shortcuts import get_object_or_404
from drf_spectacular.utils import extend_schema
from rest_framework import generics, mixins, status, viewsets
from rest_framework.decorators import action
from rest_framework.exceptions import PermissionDenied
from rest_framework.response import Response

from configs import services
from configs.api.filters import ConfigurationFilter, NodeConfigurationFilter
from configs.api.serializers import (
    CancelResultSerializer,
    ConfigurationPreviewSerializer,
    ConfigurationRequestSerializer,
    ConfigurationSerializer,
    NodeConfigurationSerializer,
    NodeLightSerializer,
)
from configs.models import Configuration, NodeConfiguration
from nodes.access import has_role, visible_testbeds
from nodes.api.permissions import TestbedRolePermission
from nodes.choices import Role
from nodes.eui import normalize_eui
from nodes.models import Node


class ConfigurationViewSet(mixins.CreateModelMixin, viewsets.ReadOnlyModelViewSet):
    """Light configurations of your testbeds, newest first; operators create them."""

    serializer_class = ConfigurationSerializer
    permission_classes = [TestbedRolePermission]
    write_role = Role.OPERATOR
    filterset_class = ConfigurationFilter
    ordering_fields = ["created_at"]

    def get_queryset(self):
        rows = NodeConfiguration.objects.select_related("node").order_by("position", "pk")
        return (
            Configuration.objects.filter(testbed__in=visible_testbeds(self.request.user))
            .select_related("testbed", "created_by")
            .prefetch_related(Prefetch("node_configurations", queryset=rows))
            .order_by("-created_at", "-pk")
        )

    def _request(self, request):
        """The validated request: its testbed, its nodes in order, and the other fields."""
        incoming = ConfigurationRequestSerializer(data=request.data, context=self.get_serializer_context())
        incoming.is_valid(raise_exception=True)
        data = dict(incoming.validated_data)
        testbed = data.pop("testbed")
        dev_euis = data.pop("nodes")
        found = {node.dev_eui: node for node in Node.objects.filter(dev_eui__in=dev_euis)}
        # A node of a testbed the user cannot see is reported as absent, not as foreign.
        missing = [eui for eui in dev_euis if eui not in found or not _visible(found[eui], request.user, testbed)]
        if missing:
            raise ValidationError({"nodes": [f"No node {eui} in testbed {testbed.slug}." for eui in missing]})
        return testbed, [found[eui] for eui in dev_euis], data

    @extend_schema(request=ConfigurationRequestSerializer, responses={201: ConfigurationSerializer})
    def create(self, request, *args, **kwargs):
        testbed, nodes, data = self._request(request)
        if not has_role(request.user, testbed, self.write_role):
            raise PermissionDenied("Only the testbed's operators and managers configure lights.")
        configuration = services.create_configuration(testbed=testbed, user=request.user, nodes=nodes, **data)
        # The configuration as the service saved it, rows included: nothing to read back.
        return Response(self.get_serializer(configuration).data, status=status.HTTP_201_CREATED)

    @extend_schema(request=ConfigurationRequestSerializer, responses={200: ConfigurationPreviewSerializer})
    @action(detail=False, methods=["post"])
    def preview(self, request):
        """What creating this configuration would do — each node's resolved light in order, the
        fingerprint clashes and the errors by field — saving nothing. Any member may preview.

        A request the planning service refuses is still answered 200, with ``valid`` false and
        its ``errors`` (those a create would answer in a 400); a malformed one is a 400.
        """
        testbed, nodes, data = self._request(request)
        data.pop("note", None)
        plan = services.plan_configuration(testbed=testbed, nodes=nodes, **data)
        return Response(ConfigurationPreviewSerializer(plan).data)

    @extend_schema(request=None, responses={200: CancelResultSerializer})
    @action(detail=True, methods=["post"])
    def cancel(self, request, pk=None):
        """Cancel the node configurations still queued (those already published go on)."""
        configuration = self.get_object()
        result = services.cancel_configuration(configuration, user=request.user)
        configuration = self.get_queryset().get(pk=configuration.pk)
        return Response(
            {
                "cancelled": result.cancelled,
                "on_their_way": result.on_their_way,
                "configuration": self.get_serializer(configuration).data,
            }
        )


def _visible(node: Node, user, testbed) -> bool:
    return node.testbed_id == testbed.pk or visible_testbeds(user).filter(pk=node.testbed_id).exists()


class TestbedLightsView(generics.ListAPIView):
    """Every node of a testbed with its current light and its pending one — what a camera should see."""

    serializer_class = NodeLightSerializer
    filter_backends = []

    def get_testbed(self):
        if not hasattr(self, "_testbed"):  # the queryset and the serializer's context both need it
            self._testbed = get_object_or_404(visible_testbeds(self.request.user), slug=self.kwargs["slug"])
        return self._testbed

    def get_queryset(self):
        if getattr(self, "swagger_fake_view", False):
            return Node.objects.none()
        return Node.objects.filter(testbed=self.get_testbed(), retired_at__isnull=True).order_by("name", "pk")

    def get_serializer_context(self):
        context = super().get_serializer_context()
        if not getattr(self, "swagger_fake_view", False):
            testbed = self.get_testbed()
            current = services.current_lights(testbed)
            intended = services.intended_lights(testbed)
            context["current"] = current
            # Pending: the intended light when it is not the current one yet.
            context["pending"] = {node_id: row for node_id, row in intended.items() if current.get(node_id) != row}
        return context


class NodeConfigurationHistoryView(generics.ListAPIView):
    """A node's configuration history, newest first."""

    serializer_class = NodeConfigurationSerializer
    filterset_class = NodeConfigurationFilter
    search_fields = []
    ordering_fields = ["queued_at"]

    def get_queryset(self):
        if getattr(self, "swagger_fake_view", False):
            return NodeConfiguration.objects.none()
        try:
            dev_eui = normalize_eui(self.kwargs["dev_eui"])
        except ValidationError:
            raise Http404 from None
        node = get_object_or_404(Node.objects.filter(testbed__in=visible_testbeds(self.request.user)), dev_eui=dev_eui)
        return NodeConfiguration.objects.filter(node=node).select_related("node").order_by("-queued_at", "-pk")
