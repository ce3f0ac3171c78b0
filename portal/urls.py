from django.urls import include, path

from portal.views import configure
from portal.views.detection import detection, detection_fragment
from portal.views.home import home
from portal.views.overview import overview

app_name = "portal"

# Every page of one testbed lives below testbeds/<slug>/ (names in portal.navigation).
testbed_pages = [
    path("", overview, name="overview"),
    path("configure/", configure.configure, name="configure"),
    path("configure/preview/", configure.preview, name="configure-preview"),
    path("configure/rows/", configure.rows, name="configure-rows"),
    path("configure/<int:pk>/cancel/", configure.cancel, name="configure-cancel"),
    path("detection/", detection, name="detection"),
    path("detection/<slug:fragment>/", detection_fragment, name="detection-fragment"),
]

urlpatterns = [
    path("", home, name="home"),
    path("testbeds/<slug:slug>/", include(testbed_pages)),
]
