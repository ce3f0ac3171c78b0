"""``manage.py run_platform``: every process of the platform in one terminal (``make run``).

Starts the Procfile's processes — ``web`` (uvicorn), ``worker`` (Celery) and
``listener`` (``mqtt_listen``) — and what a deployment would have as services:
an embedded Redis unless ``REDIS_URL`` is set, an embedded MQTT broker unless
``MQTT_URL`` is set, and the virtual network server when ``NETWORK_SERVER`` is
``virtual``. Output is prefixed per process; Ctrl-C stops them all, and so does
any one of them exiting (vlp_site.supervisor).

The embedded brokers come first: the other processes start once the brokers
answer on their ports (no "cannot connect" at start-up), and on the way out
they are stopped first, the brokers only once they have exited (no "connection
refused" while they finish).
"""

from __future__ import annotations

import os
import shlex
import socket
import sys

from django.conf import settings
from django.core.management.base import BaseCommand, CommandError

from nodes.models import Node, Testbed
from nodes.network_servers import NetworkServerError, get_network_server
from vlp_site import embedded
from vlp_site.supervisor import Supervisor

#: How long the embedded brokers, and then the web server, may take to answer.
START_TIMEOUT_S = 30.0


class Command(BaseCommand):
    help = "Run web, worker, listener and (when not configured) embedded Redis, MQTT broker and virtual network server."

    def add_arguments(self, parser):
        parser.add_argument("--host", default="127.0.0.1")
        parser.add_argument("--port", type=int, default=8000)
        parser.add_argument("--concurrency", type=int, default=4, help="Celery worker threads.")
        parser.add_argument("--airtime-scale", type=float, default=1.0, help="Virtual network server's air time.")
        parser.add_argument("--dry-run", action="store_true", help="Print the processes and exit.")

    def handle(self, *args, host, port, concurrency, airtime_scale, dry_run, **options):
        python = sys.executable
        env = dict(os.environ)
        brokers: dict[str, int] = {}  # embedded broker → the port its dependents wait for
        processes: dict[str, list[str]] = {}
        if not os.environ.get("REDIS_URL"):
            env["REDIS_URL"] = f"redis://127.0.0.1:{settings.EMBEDDED_REDIS_PORT}/0"
            brokers["redis"] = settings.EMBEDDED_REDIS_PORT
        if not os.environ.get("MQTT_URL"):
            env["MQTT_URL"] = settings.MQTT_URL
            brokers["mqtt"] = settings.EMBEDDED_MQTT_PORT
        for name, broker_port in brokers.items():
            processes[name] = [python, "-m", "vlp_site.embedded", name, "--port", str(broker_port)]
        if settings.NETWORK_SERVER == "virtual":
            processes["network-server"] = self.simulator_command(python, env["MQTT_URL"], airtime_scale)
        # Forwarding headers are read by Django from TRUSTED_PROXIES only (vlp_site.client_address).
        processes["web"] = [python, "-m", "uvicorn", "vlp_site.asgi:application", "--host", host, "--port", str(port)]
        processes["web"] += ["--lifespan", "off", "--no-proxy-headers"]
        processes["worker"] = [python, "-m", "celery", "-A", "vlp_site", "worker", "--pool=threads"]
        processes["worker"] += [
            f"--concurrency={concurrency}",
            "--loglevel=INFO",
            "--without-gossip",
            "--without-mingle",
        ]
        processes["listener"] = [python, "manage.py", "mqtt_listen"]
        env.setdefault("PYTHONUNBUFFERED", "1")
        for name, argv in processes.items():
            self.stdout.write(f"{name:>15}: {shlex.join(argv)}")
        if dry_run:
            return
        for name, broker_port in brokers.items():
            if port_open("127.0.0.1", broker_port):
                raise CommandError(
                    f"Port {broker_port} for the embedded {name} is taken (another `make run`?): stop that, or set "
                    f"EMBEDDED_{name.upper()}_PORT."
                )
        supervisor = Supervisor()
        for name, argv in processes.items():
            supervisor.add(name, argv, env=env, cwd=str(settings.BASE_DIR))
        run(supervisor, brokers, [name for name in processes if name not in brokers], web=(host, port))

    def simulator_command(self, python: str, mqtt_url: str, airtime_scale: float) -> list[str]:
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
        return [python, "-m", "simulator.network_server", *arguments]


def run(supervisor: Supervisor, brokers: dict[str, int], dependents: list[str], web: tuple[str, int] | None) -> None:
    """Start the embedded ``brokers`` (name → port), then once they answer the ``dependents``, and watch
    them until a signal asks for a stop (return) or one of them exits (CommandError); then stop the
    dependents, and the brokers last. ``web`` (host, port) is announced once it answers."""
    with supervisor.signals():
        try:
            start_and_watch(supervisor, brokers, dependents, web)
        finally:
            supervisor.stop(dependents)
            supervisor.stop(brokers)


def start_and_watch(
    supervisor: Supervisor, brokers: dict[str, int], dependents: list[str], web: tuple[str, int] | None
) -> None:
    supervisor.start(brokers)
    silent = dict(brokers)

    def brokers_answer() -> bool:
        for name, port in list(silent.items()):
            if embedded.answers(name, port):
                del silent[name]
        return not silent

    if not supervisor.wait_for(brokers_answer, START_TIMEOUT_S):
        if supervisor.stop_requested:
            return
        if exited := supervisor.first_exit:
            raise CommandError(
                f"The embedded {exited.name} stopped (rc={exited.returncode}) before it answered on port "
                f"{brokers[exited.name]}; its output is above. Nothing else was started."
            )
        raise CommandError(
            f"The embedded {', '.join(silent)} did not answer on port {', '.join(map(str, silent.values()))} "
            f"within {START_TIMEOUT_S:g} s; its output is above. Nothing else was started."
        )
    supervisor.start(dependents)
    if web is not None:
        host, port = web[0].strip("[]"), web[1]
        probe_host = {"0.0.0.0": "127.0.0.1", "": "127.0.0.1", "::": "::1"}.get(host, host)
        url = f"http://{f'[{host}]' if ':' in host else host}:{port}/"
        if supervisor.wait_for(lambda: port_open(probe_host, port), START_TIMEOUT_S):
            supervisor.say(f"Serving the platform at {url} (API docs: /api/docs/, admin: /admin/; Ctrl-C stops it)")
        elif not supervisor.stopping:
            supervisor.say(f"web does not answer at {url} after {START_TIMEOUT_S:g} s (its output is above)")
    supervisor.wait()
    if supervisor.stop_requested is None and (exited := supervisor.first_exit):
        raise CommandError(
            f"{exited.name} stopped (rc={exited.returncode}), so the platform stopped; its output is above.",
            returncode=exited.returncode if exited.returncode > 0 else 1,
        )


def port_open(host: str, port: int) -> bool:
    try:
        with socket.create_connection((host, port), timeout=0.2):
            return True
    except OSError:
        return False
