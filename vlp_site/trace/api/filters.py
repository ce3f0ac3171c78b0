import django_filters

from vlp_site.trace.models import TraceEvent


class TraceFilter(django_filters.FilterSet):
    testbed = django_filters.CharFilter(field_name="testbed__slug", help_text="Testbed slug.")
    kind = django_filters.CharFilter(lookup_expr="startswith", help_text="Kind or kind prefix, e.g. 'node.'.")
    since = django_filters.IsoDateTimeFilter(field_name="time", lookup_expr="gte")

    class Meta:
        model = TraceEvent
        fields = ["testbed", "level", "kind", "since"]
