from django.urls import path

from vlp_site.trace.consumers import TraceConsumer

websocket_urlpatterns = [path("ws/testbeds/<slug:slug>/trace/", TraceConsumer.as_asgi())]
