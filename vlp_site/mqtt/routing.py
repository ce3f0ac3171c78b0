from django.urls import path

from vlp_site.mqtt.console import MqttConsoleConsumer

websocket_urlpatterns = [path("ws/testbeds/<slug:slug>/mqtt/", MqttConsoleConsumer.as_asgi())]
