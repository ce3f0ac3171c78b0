"""``GET trace/``: the persisted trace, of the testbeds the user may see (the trace app knows no testbeds' rules)."""

from rest_framework import generics

from nodes.access import visible_testbeds
from vlp_site.trace.api.filters import TraceFilter
from vlp_site.trace.api.serializers import TraceEventSerializer
from vlp_site.trace.models import TraceEvent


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
