from django.urls import path

from vlp_site.mqtt.api import BrokerView

urlpatterns = [path("broker/", BrokerView.as_view(), name="broker")]
