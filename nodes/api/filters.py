import django_filters
from django.core.exceptions import ValidationError

from nodes.eui import normalize_eui
from nodes.models import Node


class NodeFilter(django_filters.FilterSet):
    testbed = django_filters.CharFilter(field_name="testbed__slug", help_text="Testbed slug.")
    dev_eui = django_filters.CharFilter(method="filter_dev_eui", help_text="Exact DevEUI, any spelling.")

    class Meta:
        model = Node
        fields = ["testbed", "enabled", "dev_eui"]

    def filter_dev_eui(self, queryset, name, value):
        try:
            return queryset.filter(dev_eui=normalize_eui(value))
        except ValidationError:
            return queryset.none()
