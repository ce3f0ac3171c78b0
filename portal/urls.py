from django.urls import include, path

from portal.views.home import home
from portal.views.mqtt import mqtt
from portal.views.overview import overview
from portal.views.status import status_fragment, status_home_fragment
from portal.views.trace import trace

app_name = "portal"

# Every page of one testbed lives below testbeds/<slug>/ (names in portal.navigation).
testbed_pages = [
    path("", overview, name="overview"),
    path("mqtt/", mqtt, name="mqtt"),
    path("trace/", trace, name="trace"),
    path("status/", status_fragment, name="status"),
]

urlpatterns = [
    path("", home, name="home"),
    path("status/", status_home_fragment, name="status_home"),
    path("testbeds/<slug:slug>/", include(testbed_pages)),
]
