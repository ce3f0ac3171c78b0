from django.contrib.auth import get_user_model
from drf_spectacular.types import OpenApiTypes
from drf_spectacular.utils import extend_schema_field
from rest_framework import serializers

from nodes.access import visible_testbed_with_role, visible_testbeds, visible_testbeds_with_role
from nodes.choices import Role
from nodes.eui import normalize_eui
from nodes.models import APPLICATION_ID_IN_USE, Membership, Node, Testbed
from vlp_site.validators import TextSlugRelatedField


class EUISerializerField(serializers.CharField):
    """An EUI-64 in any usual spelling in, 16 lowercase hex digits out."""

    def __init__(self, **kwargs):
        kwargs.setdefault("max_length", 32)
        super().__init__(**kwargs)

    def to_internal_value(self, data):
        value = super().to_internal_value(data)
        if value == "" and self.allow_blank:
            return value
        try:
            return normalize_eui(value)
        except Exception as exc:  # ValidationError from the shared normaliser
            raise serializers.ValidationError(getattr(exc, "messages", [str(exc)])) from None


@extend_schema_field(OpenApiTypes.STR)
class VisibleTestbedField(TextSlugRelatedField):
    """A testbed named by slug, among those the requesting user may see.

    ``with_role``: the testbed comes with the user's role in it (``has_role`` then
    needs no query), for requests that check the role next.
    """

    def __init__(self, *, with_role: bool = False, **kwargs):
        self.with_role = with_role
        super().__init__(slug_field="slug", **kwargs)

    def get_queryset(self):
        user = self.context["request"].user
        return visible_testbeds_with_role(user) if self.with_role else visible_testbeds(user)

    def to_internal_value(self, data):
        if not self.with_role:
            return super().to_internal_value(data)
        # The testbed with the user's role in one query (the write checks the role next).
        # A slug is text (a number is taken as its digits, as the ORM takes it) and has no
        # NUL, which PostgreSQL would refuse with an error instead of finding nothing.
        self.refuse_impossible(data)
        testbed = visible_testbed_with_role(self.context["request"].user, str(data))
        if testbed is None:
            self.fail("does_not_exist", slug_name=self.slug_field, value=str(data))
        return testbed


class TestbedSerializer(serializers.ModelSerializer):
    my_role = serializers.CharField(read_only=True, allow_null=True, help_text="Your role here (staff: manager).")
    node_count = serializers.IntegerField(read_only=True)

    class Meta:
        model = Testbed
        fields = [
            "slug",
            "name",
            "description",
            "application_id",
            "downlink_fport",
            "region",
            "rx2_data_rate",
            "created_at",
            "my_role",
            "node_count",
        ]
        read_only_fields = ["created_at"]

    def validate_application_id(self, value):
        # The application decides whose traffic, lights and reports a testbed holds:
        # staff, who provision the network server, set it; a manager cannot repoint it.
        request = self.context.get("request")
        current = self.instance.application_id if self.instance else ""
        if value != current and not (request and request.user.is_staff):
            raise serializers.ValidationError("Only staff set a testbed's network-server application.")
        if value and Testbed.application_id_in_use(value, exclude_pk=self.instance.pk if self.instance else None):
            raise serializers.ValidationError(APPLICATION_ID_IN_USE)
        return value


class MemberSerializer(serializers.ModelSerializer):
    username = TextSlugRelatedField(
        source="user", slug_field="username", queryset=get_user_model().objects.filter(is_active=True)
    )
    role = serializers.ChoiceField(choices=Role.choices)

    class Meta:
        model = Membership
        fields = ["username", "role", "created_at"]
        read_only_fields = ["created_at"]


class MemberUpdateSerializer(serializers.Serializer):
    role = serializers.ChoiceField(choices=Role.choices)


class NodeSerializer(serializers.ModelSerializer):
    testbed = VisibleTestbedField()
    dev_eui = EUISerializerField(help_text="16 hex digits; separators (':', '-', spaces) and case are ignored.")
    join_eui = EUISerializerField(required=False, allow_blank=True)
    created_by = serializers.SlugRelatedField(slug_field="username", read_only=True)

    class Meta:
        model = Node
        fields = [
            "dev_eui",
            "name",
            "testbed",
            "join_eui",
            "description",
            "x",
            "y",
            "z",
            "enabled",
            "created_by",
            "created_at",
            "last_seen_at",
            "battery_mv",
            "temperature_c",
            "retired_at",
        ]
        read_only_fields = ["created_at", "last_seen_at", "battery_mv", "temperature_c", "retired_at"]
        # Uniqueness is checked by the model (full_clean) so API and admin say the same.
        validators = []


class NodeCreateSerializer(NodeSerializer):
    """Add a node that exists in the network server, or create it there too (with its AppKey)."""

    create_in_network_server = serializers.BooleanField(
        write_only=True,
        required=False,
        default=False,
        help_text="True: create the device in the network server as well (needs app_key). "
        "False: the device exists there already; only add it to the inventory.",
    )
    app_key = serializers.CharField(
        write_only=True,
        required=False,
        allow_blank=False,
        max_length=64,
        trim_whitespace=True,
        style={"input_type": "password"},
        help_text="LoRaWAN 1.0.x AppKey, 32 hex digits; sent to the network server, never stored or returned.",
    )

    class Meta(NodeSerializer.Meta):
        fields = [*NodeSerializer.Meta.fields, "create_in_network_server", "app_key"]

    def validate(self, attrs):
        attrs = super().validate(attrs)
        if attrs.get("create_in_network_server") and not attrs.get("app_key"):
            raise serializers.ValidationError(
                {"app_key": ["Creating the device in the network server needs its AppKey."]}
            )
        if not attrs.get("create_in_network_server") and attrs.get("app_key"):
            raise serializers.ValidationError(
                {"app_key": ["An AppKey is only used when creating the device in the network server."]}
            )
        return attrs


class NodeUpdateSerializer(NodeSerializer):
    """A node's testbed and DevEUI are its identity: they are not changed in place."""

    testbed = serializers.SlugRelatedField(slug_field="slug", read_only=True)
    dev_eui = serializers.CharField(read_only=True)
