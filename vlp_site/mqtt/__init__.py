"""The platform's MQTT side: one broker connection per process, its state, the test console.

``connection`` holds the paho-mqtt client every process shares (worker publishes,
listener subscribes, web serves the test console); ``status`` keeps the listener's
connection state where the web can read it; ``topics`` checks topic names and filters;
``console`` is the operators' WebSocket console; ``api`` is ``GET /api/v1/broker/``;
``embedded`` runs the brokers ``manage.py run_platform`` starts when none is configured.
"""

from vlp_site.mqtt.connection import BrokerConnection, BrokerUnavailable, get_connection, parse_mqtt_url

__all__ = ["BrokerConnection", "BrokerUnavailable", "get_connection", "parse_mqtt_url"]
