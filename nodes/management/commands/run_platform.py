"""``manage.py run_platform``: every process of the platform in one terminal (``make run``).

Starts the Procfile's processes — ``web`` (uvicorn), ``worker`` (Celery) and
``listener`` (``mqtt_listen``) — and what a deployment would have as services:
an embedded Redis unless ``REDIS_URL`` is set, an embedded MQTT broker unless
``MQTT_URL`` is set, and the virtual network server when ``NETWORK_SERVER`` is
``virtual``. Output is prefixed per process (honcho); Ctrl-C stops them all, and
so does any one of them exiting.
"""

from __future__ import annotations

import os
import shlex
import sys

from django.conf import settings
from django.core.management.base import BaseCommand
from honcho.manager import Manager

from nodes.models import Node, Testbed
from nodes.network_servers import NetworkServerError, get_network_server


class Command(BaseCommand):
    help = "Run web, worker, listener and (when not configured) embedded Redis, MQTT broker and virtual network server."

    def add_arguments(self, parser):
        parser.add_argument("--host", default="127.0.0.1")
        parser.add_argument("--port", type=int, default=8000)
        parser.add_argument("--concurrency", type=int, default=4, help="Celery worker threads.")
        parser.add_argument("--airtime-scale", type=float, default=1.0, help="Virtual network server's air time.")
        parser.add_argument("--dry-run", action="store_true", help="Print the processes and exit.")

    def handle(self, *args, host, port, concurrency, airtime_scale, dry_run, **options):
        python = shlex.quote(sys.executable)
        env = dict(os.environ)
        processes: dict[str, str] = {}
        if not os.environ.get("REDIS_URL"):
            env["REDIS_URL"] = f"redis://127.0.0.1:{settings.EMBEDDED_REDIS_PORT}/0"
            processes["redis"] = f"{python} -m vlp_site.embedded redis --port {settings.EMBEDDED_REDIS_PORT}"
        if not os.environ.get("MQTT_URL"):
            env["MQTT_URL"] = settings.MQTT_URL
            processes["mqtt"] = f"{python} -m vlp_site.embedded mqtt --port {settings.EMBEDDED_MQTT_PORT}"
        if settings.NETWORK_SERVER == "virtual":
            processes["network-server"] = self.simulator_command(python, env["MQTT_URL"], airtime_scale)
        processes.update(
            {
                # Forwarding headers are read by Django from TRUSTED_PROXIES only (vlp_site.client_address).
                "web": f"{python} -m uvicorn vlp_site.asgi:application --host {host} --port {port} "
                "--lifespan off --no-proxy-headers",
                "worker": f"{python} -m celery -A vlp_site worker --pool=threads --concurrency={concurrency} "
                "--loglevel=INFO --without-gossip --without-mingle",
                "listener": f"{python} manage.py mqtt_listen",
            }
        )
        env.setdefault("PYTHONUNBUFFERED", "1")
        for name, command in processes.items():
            self.stdout.write(f"{name:>15}: {command}")
        if dry_run:
            return
        manager = Manager()
        for name, command in processes.items():
            manager.add_process(name, command, env=env, cwd=str(settings.BASE_DIR))
        manager.loop()
        sys.exit(manager.returncode)

    def simulator_command(self, python: str, mqtt_url: str, airtime_scale: float) -> str:
        """The virtual network server, knowing the nodes of the inventory (they join and report alive)."""
        ns = get_network_server()
        devices = []
        for node in Node.objects.select_related("testbed").filter(enabled=True):
            try:
                devices += ["--device", f"{ns.application_id(node.testbed)}:{node.dev_eui}"]
            except NetworkServerError:
                continue
        first = Testbed.objects.order_by("pk").first()
        region, data_rate = (first.region, first.rx2_data_rate) if first else ("EU868", 0)
        arguments = [
            "--mqtt-url",
            mqtt_url,
            "--region",
            region,
            "--data-rate",
            str(data_rate),
            "--airtime-scale",
            str(airtime_scale),
            *devices,
        ]
        return f"{python} -m simulator.network_server " + " ".join(shlex.quote(a) for a in arguments)
