"""Network-server adapters behind one interface (``base.NetworkServer``).

``get_network_server()`` returns the deployment's adapter, chosen by the
``NETWORK_SERVER`` setting: ``chirpstack`` (v4), ``tts`` (The Things Stack v3) or
``virtual`` (the simulator). Tokens and addresses come from the environment.
"""

from __future__ import annotations

from functools import cache

from django.conf import settings
from django.core.signals import setting_changed

from nodes.network_servers.base import (
    Device,
    DeviceRefused,
    Event,
    EventKind,
    MalformedEvent,
    NetworkServer,
    NetworkServerError,
    NetworkServerUnavailable,
    NotConfigured,
    normalize_app_key,
)

__all__ = [
    "Device",
    "DeviceRefused",
    "Event",
    "EventKind",
    "MalformedEvent",
    "NetworkServer",
    "NetworkServerError",
    "NetworkServerUnavailable",
    "NotConfigured",
    "get_network_server",
    "normalize_app_key",
]


def build(name: str) -> NetworkServer:
    if name == "chirpstack":
        from nodes.network_servers.chirpstack import ChirpStack

        return ChirpStack(
            api_url=settings.CHIRPSTACK_API_URL,
            token=settings.CHIRPSTACK_API_TOKEN,
            device_profile_id=settings.CHIRPSTACK_DEVICE_PROFILE_ID,
            tls=settings.CHIRPSTACK_API_TLS,
            timeout_s=settings.NETWORK_SERVER_TIMEOUT_S,
        )
    if name == "tts":
        from nodes.network_servers.tts import TheThingsStack

        return TheThingsStack(
            api_url=settings.TTS_API_URL,
            api_key=settings.TTS_API_KEY,
            frequency_plan_id=settings.TTS_FREQUENCY_PLAN_ID,
            lorawan_version=settings.TTS_LORAWAN_VERSION,
            lorawan_phy_version=settings.TTS_LORAWAN_PHY_VERSION,
            device_id_prefix=settings.TTS_DEVICE_ID_PREFIX,
            timeout_s=settings.NETWORK_SERVER_TIMEOUT_S,
        )
    if name == "virtual":
        from nodes.network_servers.virtual import VirtualNetworkServer

        return VirtualNetworkServer()
    raise ValueError(f"unknown network server {name!r}")


@cache
def get_network_server() -> NetworkServer:
    """The adapter of this deployment (one per process)."""
    return build(settings.NETWORK_SERVER)


def _forget(setting, **kwargs):
    if setting == "NETWORK_SERVER" or setting.startswith(("CHIRPSTACK_", "TTS_")):
        get_network_server.cache_clear()


setting_changed.connect(_forget)
