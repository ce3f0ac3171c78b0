from django.urls import include, path
from rest_framework.routers import SimpleRouter

from nodes.api.trace import TraceListView
from nodes.api.views import MemberViewSet, NodeViewSet, TestbedViewSet

router = SimpleRouter()
router.register("testbeds", TestbedViewSet, basename="testbed")
router.register("nodes", NodeViewSet, basename="node")

members = SimpleRouter()
members.register("members", MemberViewSet, basename="testbed-member")

urlpatterns = [
    path("testbeds/<slug:testbed_slug>/", include(members.urls)),
    *router.urls,
    path("trace/", TraceListView.as_view(), name="trace-list"),
]
