import django_filters
from rest_framework import generics

from nodes.access import visible_testbeds
from vlp_site.trace.api.serializers import TraceEventSerializer
from vlp_site.trace.models import TraceEvent


class TraceFilter(django_filters.FilterSet):
    testbed = django_filters.CharFilter(field_name="testbed__slug", help_text="Testbed slug.")
    kind = django_filters.CharFilter(lookup_expr="startswith", help_text="Kind or kind prefix, e.g. 'node.'.")
    since = django_filters.IsoDateTimeFilter(field_name="time", lookup_expr="gte")

    class Meta:
        model = TraceEvent
        fields = ["testbed", "level", "kind", "since"]


class TraceListView(generics.ListAPIView):
    """The persisted system trace of your testbeds, newest first."""

    serializer_class = TraceEventSerializer
    filterset_class = TraceFilter
    search_fields = ["message"]
    ordering_fields = []

    def get_queryset(self):
        return (
            TraceEvent.objects.filter(testbed__in=visible_testbeds(self.request.user))
            .select_related("testbed", "actor")
            .order_by("-time", "-pk")
        )
