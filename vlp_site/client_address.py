"""The address of the client behind a request, trusting forwarding headers only from named proxies.

``X-Forwarded-For`` is whatever the client wrote unless the connection comes from a
proxy we run: trusted blindly, rotating it defeats every per-client limit. With
``TRUSTED_PROXIES`` empty (the default) the connection's own address is the client;
with it set, the header is read from the right, skipping our proxies, and the first
address that is not one of them is the client.
"""

from __future__ import annotations

import ipaddress

from django.conf import settings


def _parse(value: str):
    try:
        return ipaddress.ip_address(value.strip().strip("[]"))
    except ValueError:
        return None


def _trusted(address, networks) -> bool:
    return address is not None and any(address in network for network in networks)


def trusted_proxy_networks() -> list:
    return [ipaddress.ip_network(entry, strict=False) for entry in settings.TRUSTED_PROXIES]


def client_address(meta) -> str:
    """The client's address from a request's ``META`` (``REMOTE_ADDR``, ``HTTP_X_FORWARDED_FOR``)."""
    remote = meta.get("REMOTE_ADDR") or ""
    networks = trusted_proxy_networks()
    if not networks or not _trusted(_parse(remote), networks):
        return remote
    for hop in reversed(meta.get("HTTP_X_FORWARDED_FOR", "").split(",")):
        address = _parse(hop)
        if address is None:
            return remote  # a hop we cannot read: stop at the last proxy we know
        if not _trusted(address, networks):
            return str(address)
    return remote
