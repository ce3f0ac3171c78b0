from django.urls import path

from vlp_site.trace.api.views import TraceListView

urlpatterns = [path("trace/", TraceListView.as_view(), name="trace-list")]
