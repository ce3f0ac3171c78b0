from django.urls import path

from nodes.sockets.mqtt_console import MqttConsoleConsumer
from nodes.sockets.trace import TraceConsumer

websocket_urlpatterns = [
    path("ws/testbeds/<slug:slug>/trace/", TraceConsumer.as_asgi()),
    path("ws/testbeds/<slug:slug>/mqtt/", MqttConsoleConsumer.as_asgi()),
]
