from django.urls import include, path

from portal.views import configure
from portal.views import members as members_views
from portal.views import nodes as nodes_views
from portal.views.detection import detection, detection_fragment
from portal.views.home import home
from portal.views.mqtt import mqtt
from portal.views.overview import overview
from portal.views.status import status_fragment, status_home_fragment
from portal.views.trace import trace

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
    path("nodes/", nodes_views.nodes, name="nodes"),
    path("nodes/add/", nodes_views.node_create, name="node-create"),
    path("nodes/states/", nodes_views.node_states, name="node-states"),
    path("nodes/retire/", nodes_views.node_retire_lookup, name="node-retire-lookup"),
    path("nodes/<str:dev_eui>/", nodes_views.node, name="node"),
    path("nodes/<str:dev_eui>/edit/", nodes_views.node_edit, name="node-edit"),
    path("nodes/<str:dev_eui>/retire/", nodes_views.node_retire, name="node-retire"),
    path("nodes/<str:dev_eui>/purge/", nodes_views.node_purge, name="node-purge"),
    path("members/", members_views.members, name="members"),
    path("members/add/", members_views.member_add, name="member-add"),
    path("members/<str:username>/role/", members_views.member_role, name="member-role"),
    path("members/<str:username>/remove/", members_views.member_remove, name="member-remove"),
    path("mqtt/", mqtt, name="mqtt"),
    path("trace/", trace, name="trace"),
    path("status/", status_fragment, name="status"),
]

urlpatterns = [
    path("", home, name="home"),
    path("status/", status_home_fragment, name="status_home"),
    path("testbeds/<slug:slug>/", include(testbed_pages)),
]
