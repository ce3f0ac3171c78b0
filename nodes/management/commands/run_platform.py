"""``manage.py run_platform``: every process of the platform in one terminal (``make run``).

Starts the Procfile's processes — ``web`` (uvicorn), ``worker`` (Celery) and
``listener`` (``mqtt_listen``) — and what a deployment would have as services:
an embedded Redis unless ``REDIS_URL`` is set, an embedded MQTT broker unless
``MQTT_URL`` is set, and the virtual network server when ``NETWORK_SERVER`` is
``virtual``. Output is prefixed per process (honcho); Ctrl-C stops them all, and
so does any one of them exiting.

The embedded brokers come first: the other processes start once the brokers
answer on their ports (no "cannot connect" at start-up), and on the way out
they are stopped first, the brokers only once they have exited (no "connection
refused" while they finish).
"""

from __future__ import annotations

import datetime
import multiprocessing
import os
import queue
import shlex
import signal
import socket
import sys
import time

from django.conf import settings
from django.core.management.base import BaseCommand, CommandError
from honcho.manager import KILL_WAIT, SIGNALS, Manager
from honcho.printer import Message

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
        brokers: dict[str, int] = {}  # embedded broker → the port its dependents wait for
        if not os.environ.get("REDIS_URL"):
            env["REDIS_URL"] = f"redis://127.0.0.1:{settings.EMBEDDED_REDIS_PORT}/0"
            processes["redis"] = f"{python} -m vlp_site.embedded redis --port {settings.EMBEDDED_REDIS_PORT}"
            brokers["redis"] = settings.EMBEDDED_REDIS_PORT
        if not os.environ.get("MQTT_URL"):
            env["MQTT_URL"] = settings.MQTT_URL
            processes["mqtt"] = f"{python} -m vlp_site.embedded mqtt --port {settings.EMBEDDED_MQTT_PORT}"
            brokers["mqtt"] = settings.EMBEDDED_MQTT_PORT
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
        for name, port in brokers.items():
            if port_open("127.0.0.1", port):
                raise CommandError(
                    f"Port {port} for the embedded {name} is taken (another `make run`?): stop that, or set "
                    f"EMBEDDED_{name.upper()}_PORT."
                )
        manager = StagedManager(brokers)
        for name, command in processes.items():
            manager.add_process(name, command, env=env, cwd=str(settings.BASE_DIR))
        manager.loop()
        # Ctrl-C or SIGTERM, and every process stopped in order: a clean stop.
        sys.exit(0 if manager.stopped_on_request else manager.returncode)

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


def port_open(host: str, port: int) -> bool:
    try:
        with socket.create_connection((host, port), timeout=0.2):
            return True
    except OSError:
        return False


# What a broker answers once it serves: Redis a PING, an MQTT broker a CONNECT (3.1.1,
# clean session), which the probe ends with a DISCONNECT. A bare TCP connect would do,
# but amqtt logs an error for a client that sends nothing.
_MQTT_PROBE_ID = b"vlp-run-platform-probe"
_PROBES = {
    "redis": (b"*1\r\n$4\r\nPING\r\n", b"+PONG", b""),
    "mqtt": (
        bytes([0x10, 12 + len(_MQTT_PROBE_ID)])
        + b"\x00\x04MQTT\x04\x02\x00\x3c"
        + len(_MQTT_PROBE_ID).to_bytes(2, "big")
        + _MQTT_PROBE_ID,
        b"\x20\x02",
        b"\xe0\x00",
    ),
}


def broker_answers(name: str, port: int, host: str = "127.0.0.1") -> bool:
    """Whether the embedded broker ``name`` (``redis`` or ``mqtt``) on ``port`` serves."""
    request, answer, goodbye = _PROBES[name]
    try:
        with socket.create_connection((host, port), timeout=0.5) as sock:
            sock.sendall(request)
            received = b""
            while len(received) < len(answer):
                chunk = sock.recv(64)
                if not chunk:
                    return False
                received += chunk
            if goodbye:
                sock.sendall(goodbye)
            return received.startswith(answer)
    except OSError:
        return False


class StagedManager(Manager):
    """honcho's Manager in two stages: the embedded brokers, then everything else.

    The dependents start once every broker answers on its port, and stop
    first; the brokers get SIGTERM once the dependents have exited. As in honcho,
    any process exiting stops them all, and a process that outlives its SIGTERM by
    ``KILL_WAIT`` seconds is killed.
    """

    #: How long the brokers may take to listen.
    START_TIMEOUT_S = 30.0

    def __init__(self, brokers: dict[str, int], printer=None):
        super().__init__(printer)
        self.brokers = brokers
        self.stopped_on_request = False
        self._signalled: set[str] = set()  # the processes SIGTERM went to
        self._stage_since = self._clock.now()  # the latest SIGTERM or SIGKILL

    # --- the loop

    def loop(self):
        try:
            self._loop()
        except BaseException:
            # Never leave the processes running behind us (their supervisors are not daemons,
            # so Python's exit would wait for them): stop them in order, then re-raise.
            self.terminate()
            self._wait_stopped()
            raise

    def _loop(self):
        def on_signal(signum, _frame):
            self._system_print(f"{SIGNALS[signum]['name']} received: stopping\n")
            self.stopped_on_request = True
            self.returncode = SIGNALS[signum]["rc"]
            self.terminate()

        signal.signal(signal.SIGTERM, on_signal)
        signal.signal(signal.SIGINT, on_signal)
        self._start_processes([name for name in self._processes if name in self.brokers])
        if self._wait_for_brokers():
            self._start_processes([name for name in self._processes if name not in self.brokers])
        else:
            self.terminate()
        self._wait_stopped()

    def _wait_stopped(self) -> None:
        while not self._all_stopped_or_unstarted():
            self._pump(0.1)
            if not self._terminating and self._any_stopped():
                self.terminate()
            self._advance_stop()
        self._pump(0.0)

    def _wait_for_brokers(self) -> bool:
        deadline = time.monotonic() + self.START_TIMEOUT_S
        waiting = dict(self.brokers)
        while waiting:
            self._pump(0.1)
            if self._terminating or self._any_stopped():
                return False
            waiting = {name: port for name, port in waiting.items() if not broker_answers(name, port)}
            if time.monotonic() > deadline:
                self._system_print(f"{', '.join(waiting)} did not listen within {self.START_TIMEOUT_S:g} s\n")
                return False
        return True

    def _start_processes(self, names: list[str]) -> None:
        for name in names:
            entry = self._processes[name]
            entry["process"] = multiprocessing.Process(name=name, target=entry["obj"].run, args=(self.events, True))
            entry["process"].start()
        # Wait for their start messages, so a stop knows their pids.
        while any(self._processes[name].get("pid") is None for name in names):
            self._pump(0.1)

    def _pump(self, timeout: float) -> None:
        """Print and record what the processes reported, waiting up to ``timeout`` for the first."""
        while True:
            try:
                msg = self.events.get(timeout=timeout)
            except queue.Empty:
                return
            timeout = 0.0
            if msg.type == "line":
                self._write(msg)
            elif msg.type == "start":
                self._processes[msg.name]["pid"] = msg.data["pid"]
                self._system_print(f"{msg.name} started (pid={msg.data['pid']})\n")
            elif msg.type == "stop":
                self._processes[msg.name]["returncode"] = msg.data["returncode"]
                self._system_print(f"{msg.name} stopped (rc={msg.data['returncode']})\n")
                if self.returncode is None:
                    self.returncode = msg.data["returncode"]

    def _write(self, msg) -> None:
        # A terminal or pipe that went away (`make run | tee`, and tee got the Ctrl-C) must
        # not stop the supervisor halfway: the processes are still stopped in order.
        if self._printer is None:
            return
        try:
            self._printer.write(msg)
        except OSError:
            self._printer = None

    def _system_print(self, data):
        self._write(Message(type="line", data=data, time=self._clock.now(), name="system", colour=None))

    # --- stopping in order

    def terminate(self):
        if self._terminating:
            return
        self._terminating = True
        self._advance_stop()

    def _running(self, names) -> list[str]:
        return [
            name
            for name in names
            if self._processes[name].get("pid") is not None and "returncode" not in self._processes[name]
        ]

    def _advance_stop(self) -> None:
        """SIGTERM to the running dependents, or once they are gone to the brokers; SIGKILL
        to what outlives its SIGTERM by KILL_WAIT seconds."""
        if not self._terminating:
            return
        stage = self._running(n for n in self._processes if n not in self.brokers) or self._running(self.brokers)
        for name in stage:
            if name not in self._signalled:
                self._signalled.add(name)
                self._stage_since = self._clock.now()
                self._system_print(f"sending SIGTERM to {name} (pid {self._processes[name]['pid']})\n")
                self._procmgr.terminate(self._processes[name]["pid"])
        if stage and self._clock.now() - self._stage_since > datetime.timedelta(seconds=KILL_WAIT):
            for name in stage:
                self._system_print(f"sending SIGKILL to {name} (pid {self._processes[name]['pid']})\n")
                self._procmgr.kill(self._processes[name]["pid"])
            self._stage_since = self._clock.now()

    def _all_stopped_or_unstarted(self) -> bool:
        return all("returncode" in p or p.get("pid") is None for p in self._processes.values())
