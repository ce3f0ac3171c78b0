import re

import django_filters
from django.core.exceptions import ValidationError
from django.db.models import Q
from rest_framework.filters import SearchFilter

from nodes.eui import normalize_eui
from nodes.models import Node
from vlp_site.filters import StrictBooleanFilter


class NodeFilter(django_filters.FilterSet):
    testbed = django_filters.CharFilter(field_name="testbed__slug", help_text="Testbed slug.")
    dev_eui = django_filters.CharFilter(method="filter_dev_eui", help_text="Exact DevEUI, any spelling.")
    enabled = StrictBooleanFilter(help_text="true or false.")
    retired = StrictBooleanFilter(
        method="filter_retired", help_text="true: only retired nodes. Without it, or false: nodes in service."
    )

    class Meta:
        model = Node
        fields = ["testbed", "enabled", "dev_eui", "retired"]

    def filter_retired(self, queryset, name, value):
        return queryset.filter(retired_at__isnull=not value)

    def filter_dev_eui(self, queryset, name, value):
        try:
            return queryset.filter(dev_eui=normalize_eui(value))
        except ValidationError:
            return queryset.none()


_EUI_SEPARATORS = re.compile(r"[\s:\-]")
_HEX = re.compile(r"^[0-9a-f]+$")


class NodeSearchFilter(SearchFilter):
    """``?search=``: each term in the name, or in the DevEUI in any spelling (``70-B3-D5``, ``70:b3``)."""

    def filter_queryset(self, request, queryset, view):
        return search_nodes(queryset, self.get_search_terms(request))


def search_nodes(queryset, terms):
    """Nodes matching every term: in the name, or in the DevEUI in any spelling (the portal's search too)."""
    for term in terms:
        match = Q(name__icontains=term)
        compact = _EUI_SEPARATORS.sub("", term).lower()
        if compact.startswith("0x"):
            compact = compact[2:]
        if compact and _HEX.match(compact):
            match |= Q(dev_eui__contains=compact)
        queryset = queryset.filter(match)
    return queryset
