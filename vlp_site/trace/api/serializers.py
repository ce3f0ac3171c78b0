from rest_framework import serializers

from vlp_site.trace.models import TraceEvent


class TraceEventSerializer(serializers.ModelSerializer):
    testbed = serializers.SlugRelatedField(slug_field="slug", read_only=True)
    actor = serializers.SlugRelatedField(slug_field="username", read_only=True)

    class Meta:
        model = TraceEvent
        fields = ["id", "testbed", "time", "level", "kind", "message", "data", "actor"]
        read_only_fields = fields
