"""The virtual network server (``simulator/network_server``): ChirpStack's MQTT formats.

It stands in for the lab: it answers every downlink with ``txack`` and the node's
fPort 2 report, for any DevEUI it is addressed with, so devices need not be created
in it — except a device deleted here, whose downlinks it refuses from then on, as
ChirpStack does. It has no gRPC API: creating and deleting a device write its
registry, one retained MQTT message per device (``DEVICE_TOPIC``), which the server
reads at any time, also when it starts later. A testbed without an application id
uses its slug as the virtual application.
"""

from __future__ import annotations

import json

from nodes.network_servers.base import NetworkServerUnavailable
from nodes.network_servers.chirpstack import ChirpStackFormats
from vlp_site.mqtt import BrokerUnavailable, get_connection

# The registry's topic of one device; simulator.network_server.server subscribes to it.
DEVICE_TOPIC = "vlp-virtual/devices/{dev_eui}"


class VirtualNetworkServer(ChirpStackFormats):
    name = "virtual"

    def application_id(self, testbed) -> str:
        return testbed.application_id or testbed.slug

    def create_device(self, device, app_key) -> None:
        self._registry(device.dev_eui, json.dumps({"application_id": device.application_id}).encode())

    def delete_device(self, application_id, dev_eui) -> bool:
        self._registry(dev_eui, b"")
        return True

    @staticmethod
    def _registry(dev_eui: str, payload: bytes) -> None:
        try:
            get_connection().publish(DEVICE_TOPIC.format(dev_eui=dev_eui), payload, qos=1, retain=True)
        except BrokerUnavailable as exc:
            raise NetworkServerUnavailable(f"the virtual network server's registry: {exc}") from None

    def get_device(self, application_id, dev_eui) -> dict | None:
        return {"dev_eui": dev_eui, "application_id": application_id, "virtual": True}
