import django_filters
from django.core.exceptions import ValidationError

from configs.choices import State
from configs.models import Configuration, NodeConfiguration
from nodes.eui import normalize_eui


def _by_dev_eui(queryset, field: str, value: str):
    try:
        return queryset.filter(**{field: normalize_eui(value)})
    except ValidationError:
        return queryset.none()


class ConfigurationFilter(django_filters.FilterSet):
    testbed = django_filters.CharFilter(field_name="testbed__slug", help_text="Testbed slug.")
    node = django_filters.CharFilter(method="filter_node", help_text="Configurations that include this DevEUI.")
    state = django_filters.ChoiceFilter(
        choices=State.choices, method="filter_state", help_text="Configurations with a node in this state."
    )
    created_after = django_filters.IsoDateTimeFilter(field_name="created_at", lookup_expr="gte")
    created_before = django_filters.IsoDateTimeFilter(field_name="created_at", lookup_expr="lt")

    class Meta:
        model = Configuration
        fields = ["testbed", "modulation", "node", "state", "created_after", "created_before"]

    def filter_node(self, queryset, name, value):
        return _by_dev_eui(queryset, "node_configurations__node__dev_eui", value).distinct()

    def filter_state(self, queryset, name, value):
        return queryset.filter(node_configurations__state=value).distinct()


class NodeConfigurationFilter(django_filters.FilterSet):
    queued_after = django_filters.IsoDateTimeFilter(field_name="queued_at", lookup_expr="gte")
    queued_before = django_filters.IsoDateTimeFilter(field_name="queued_at", lookup_expr="lt")

    class Meta:
        model = NodeConfiguration
        fields = ["state", "modulation", "queued_after", "queued_before"]
