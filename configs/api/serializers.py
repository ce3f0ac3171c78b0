from drf_spectacular.types import OpenApiTypes
from drf_spectacular.utils import extend_schema_field
from rest_framework import serializers

from configs.choices import Modulation, Parameter, State
from configs.models import Configuration, NodeConfiguration, describe
from configs.pacing import expected_completion
from nodes.api.serializers import EUISerializerField, VisibleTestbedField


class NodeConfigurationSerializer(serializers.ModelSerializer):
    """One node's share of a configuration and where its delivery stands."""

    dev_eui = serializers.CharField(source="node.dev_eui", read_only=True)
    node = serializers.CharField(source="node.name", read_only=True)
    configuration = serializers.IntegerField(source="configuration_id", read_only=True)
    payload_hex = serializers.SerializerMethodField()
    achieved_frequency_hz = serializers.FloatField(read_only=True, allow_null=True)
    light = serializers.CharField(source="describe_light", read_only=True)
    next_attempt_at = serializers.DateTimeField(
        read_only=True, allow_null=True, help_text="When a publish the broker refused is tried again."
    )

    class Meta:
        model = NodeConfiguration
        fields = [
            "id",
            "configuration",
            "position",
            "dev_eui",
            "node",
            "modulation",
            "frequency_hz",
            "duty_cycle_pct",
            "amplitude_pct",
            "phase_deg",
            "light",
            "payload_hex",
            "downlink_id",
            "state",
            "reason",
            "achieved_frequency_hz",
            "queued_at",
            "published_at",
            "sent_at",
            "applied_at",
            "failed_at",
            "expected_send_at",
            "airtime_ms",
            "attempts",
            "next_attempt_at",
        ]
        read_only_fields = fields

    def get_payload_hex(self, obj) -> str:
        return bytes(obj.payload).hex()


class ConfigurationSerializer(serializers.ModelSerializer):
    testbed = serializers.SlugRelatedField(slug_field="slug", read_only=True)
    created_by = serializers.SlugRelatedField(slug_field="username", read_only=True)
    node_configurations = NodeConfigurationSerializer(source="node_rows", many=True, read_only=True)
    expected_completion_at = serializers.SerializerMethodField(
        help_text="When the last downlink is expected on air, by the gateway's duty-cycle pacing."
    )
    progress = serializers.SerializerMethodField(help_text="How many node configurations are in each state.")

    class Meta:
        model = Configuration
        fields = [
            "id",
            "testbed",
            "created_by",
            "created_at",
            "modulation",
            "frequency_hz",
            "duty_cycle_pct",
            "amplitude_pct",
            "phase_deg",
            "step",
            "node_order",
            "allow_duplicates",
            "note",
            "expected_completion_at",
            "progress",
            "node_configurations",
        ]
        read_only_fields = fields

    @extend_schema_field(OpenApiTypes.DATETIME)
    def get_expected_completion_at(self, obj):
        end = expected_completion(obj.node_rows)
        return None if end is None else serializers.DateTimeField().to_representation(end)

    @extend_schema_field({"type": "object", "additionalProperties": {"type": "integer"}})
    def get_progress(self, obj) -> dict:
        counts = dict.fromkeys(State.values, 0)
        for row in obj.node_rows:
            counts[row.state] += 1
        return counts


class CancelResultSerializer(serializers.Serializer):
    cancelled = serializers.IntegerField(help_text="Queued node configurations now failed as cancelled.")
    on_their_way = serializers.IntegerField(help_text="Already published or sent; these go on.")
    configuration = ConfigurationSerializer()


class ConfigurationRequestSerializer(serializers.Serializer):
    """A request to light one node, or several in order with a step per parameter."""

    testbed = VisibleTestbedField(with_role=True)  # the view checks the operator role next
    modulation = serializers.ChoiceField(choices=Modulation.choices)
    nodes = serializers.ListField(
        child=EUISerializerField(),
        allow_empty=False,
        max_length=1000,
        help_text="DevEUIs, in the order the step is applied (node i gets base + i·step).",
    )
    frequency_hz = serializers.IntegerField(required=False, allow_null=True)
    duty_cycle_pct = serializers.IntegerField(required=False, allow_null=True)
    amplitude_pct = serializers.IntegerField(required=False, allow_null=True)
    phase_deg = serializers.IntegerField(required=False, allow_null=True)
    step = serializers.DictField(
        child=serializers.IntegerField(),
        required=False,
        default=dict,
        help_text=f"Increment per node of any of: {', '.join(Parameter.values)}.",
    )
    allow_duplicates = serializers.BooleanField(required=False, default=False)
    note = serializers.CharField(required=False, allow_blank=True, default="", max_length=2000)

    def validate_step(self, value):
        unknown = sorted(set(value) - set(Parameter.values))
        if unknown:
            raise serializers.ValidationError(
                f"Unknown parameter(s) {', '.join(unknown)}; use {', '.join(Parameter.values)}."
            )
        return value


class NodeLightSerializer(serializers.Serializer):
    """A node with its current light (latest applied) and the light it is about to get, if any."""

    dev_eui = serializers.CharField()
    name = serializers.CharField()
    enabled = serializers.BooleanField()
    x = serializers.FloatField(allow_null=True)
    y = serializers.FloatField(allow_null=True)
    z = serializers.FloatField(allow_null=True)
    current = serializers.SerializerMethodField()
    pending = serializers.SerializerMethodField()

    def _row(self, node, key):
        row = self.context[key].get(node.pk)
        return None if row is None else NodeConfigurationSerializer(row, context=self.context).data

    def get_current(self, node) -> NodeConfigurationSerializer(allow_null=True):
        return self._row(node, "current")

    def get_pending(self, node) -> NodeConfigurationSerializer(allow_null=True):
        return self._row(node, "pending")


class PlannedLightSerializer(serializers.Serializer):
    """One node's resolved light in a preview, with what would keep it from being configured."""

    position = serializers.IntegerField(help_text="Index of the node in the request's order (from 0).")
    dev_eui = serializers.CharField(source="node.dev_eui")
    node = serializers.CharField(source="node.name")
    frequency_hz = serializers.IntegerField(source="values.frequency_hz", allow_null=True)
    duty_cycle_pct = serializers.IntegerField(source="values.duty_cycle_pct", allow_null=True)
    amplitude_pct = serializers.IntegerField(source="values.amplitude_pct", allow_null=True)
    phase_deg = serializers.IntegerField(source="values.phase_deg", allow_null=True)
    light = serializers.SerializerMethodField(help_text="The light as a person reads it ('' when out of range).")
    problem = serializers.CharField(help_text="Why these parameters cannot be sent ('' when they can).")
    clash = serializers.CharField(help_text="The node that already takes this fingerprint ('' when none).")

    def get_light(self, planned) -> str:
        return "" if planned.light is None else describe(planned.light)


class ConfigurationPreviewSerializer(serializers.Serializer):
    """What a configuration request would do, as the planning service answers it; nothing is saved."""

    valid = serializers.BooleanField(source="ok", help_text="Whether creating it now would succeed.")
    lights = PlannedLightSerializer(many=True)
    clashes = serializers.SerializerMethodField(help_text="One sentence per node whose fingerprint is taken.")
    errors = serializers.DictField(
        child=serializers.ListField(child=serializers.CharField()),
        help_text="The service's messages by request field, as a create would answer them in a 400.",
    )
    expected_completion_at = serializers.DateTimeField(
        allow_null=True, help_text="When the last downlink would be through if sent now, by the pacing."
    )

    def get_clashes(self, plan) -> list[str]:
        return [
            f"{planned.node.name} ({planned.node.dev_eui}) would show {describe(planned.light)}, "
            f"the same fingerprint as {planned.clash}."
            for planned in plan.clashes
        ]
