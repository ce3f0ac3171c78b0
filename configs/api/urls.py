from django.urls import path
from rest_framework.routers import SimpleRouter

from configs.api.views import ConfigurationViewSet, NodeConfigurationHistoryView, TestbedLightsView

router = SimpleRouter()
router.register("configurations", ConfigurationViewSet, basename="configuration")

urlpatterns = [
    path(
        "nodes/<str:dev_eui>/configurations/",
        NodeConfigurationHistoryView.as_view(),
        name="node-configuration-history",
    ),
    path("testbeds/<slug:slug>/lights/", TestbedLightsView.as_view(), name="testbed-lights"),
    *router.urls,
]
