"""The virtual network server (``simulator/network_server``): ChirpStack's MQTT formats, no device API.

It stands in for the lab: it answers every downlink with ``txack`` and the node's
fPort 2 report, for any DevEUI it is addressed with, so devices need not be created
in it; creating and deleting a device succeed and change nothing. A testbed without
an application id uses its slug as the virtual application.
"""

from __future__ import annotations

from nodes.network_servers.chirpstack import ChirpStackFormats


class VirtualNetworkServer(ChirpStackFormats):
    name = "virtual"

    def application_id(self, testbed) -> str:
        return testbed.application_id or testbed.slug

    def create_device(self, device, app_key) -> None:
        return None

    def delete_device(self, application_id, dev_eui) -> bool:
        return True

    def get_device(self, application_id, dev_eui) -> dict | None:
        return {"dev_eui": dev_eui, "application_id": application_id, "virtual": True}
