"""A whole platform in real processes, for the integration tests and the benchmarks.

``Platform`` starts a private Mosquitto on a free port, creates a fresh PostgreSQL
database, migrates and seeds it, and runs the web (uvicorn), a Celery worker, the
listener and the virtual network server against it and the machine's Redis — the
same commands as the Procfile. It never touches the machine's shared Mosquitto or
another database, and removes what it made on ``stop()``.

Services are found at ``INTEGRATION_DATABASE_URL`` (default: the server of
``DATABASE_URL`` when it is PostgreSQL, else ``postgres://postgres@127.0.0.1:5432/postgres``;
used only to create and drop the test database) and ``INTEGRATION_REDIS_URL``
(default ``redis://127.0.0.1:6379/13``).
"""

from __future__ import annotations

import base64
import http.client
import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.parse
from pathlib import Path

import redis

ROOT = Path(__file__).resolve().parent.parent
# Password users of every seeded testbed, for a browser to log in at /accounts/login/: the
# "operator" (the token's user) is a manager of every testbed, the "viewer" only views.
LOGINS = {"operator": "it-operator", "viewer": "it-viewer"}
STARTUP_TIMEOUT_S = 90  # for each process of the platform to come up
PYTHON = sys.executable

SEED = r"""
import json
from django.contrib.auth import get_user_model
from rest_framework.authtoken.models import Token
from nodes import services
from nodes.models import Node, Testbed
spec = json.loads(input())
# The password users are the browser tests' logins (LOGINS).
user = get_user_model().objects.create_user("operator", password=spec["logins"]["operator"])
viewer = get_user_model().objects.create_user("viewer", password=spec["logins"]["viewer"])
token = Token.objects.create(user=user).key
# The harness's own probe of where listeners run (GET /api/v1/broker/ names them to staff only).
staff = get_user_model().objects.create_user("harness", password="it-harness", is_staff=True)
out = {"token": token, "staff_token": Token.objects.create(user=staff).key, "testbeds": {}}
for tb in spec["testbeds"]:
    testbed = Testbed.objects.create(name=tb["slug"], slug=tb["slug"], application_id=tb["slug"],
                                     region=tb.get("region", "EU868"), rx2_data_rate=tb.get("dr", 0))
    services.set_membership(testbed=testbed, member=user, role="manager", user=user)
    services.set_membership(testbed=testbed, member=viewer, role="viewer", user=user)
    nodes = [Node(testbed=testbed, name=f"n{i:04}", dev_eui=f"{tb['eui_prefix']}{i:06x}") for i in range(tb["nodes"])]
    Node.objects.bulk_create(nodes)
    out["testbeds"][tb["slug"]] = [n.dev_eui for n in nodes]
print("SEED" + json.dumps(out))
"""


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def port_open(port: int, host: str = "127.0.0.1") -> bool:
    with socket.socket() as sock:
        sock.settimeout(0.2)
        return sock.connect_ex((host, port)) == 0


def wait_until(condition, timeout: float, interval: float = 0.05, what: str = "condition"):
    deadline = time.monotonic() + timeout
    while True:
        value = condition()
        if value:
            return value
        if time.monotonic() > deadline:
            raise TimeoutError(f"timed out after {timeout:g} s waiting for {what}")
        time.sleep(interval)


def missing_services() -> list[str]:
    """Why the integration parts cannot run here (empty when they can)."""
    import psycopg
    import redis

    missing = []
    if shutil.which("mosquitto") is None and not Path("/usr/sbin/mosquitto").exists():
        missing.append("the mosquitto binary")
    try:
        psycopg.connect(admin_database_url(), connect_timeout=2).close()
    except Exception as exc:
        missing.append(f"PostgreSQL at {admin_database_url()} ({exc.__class__.__name__})")
    try:
        redis.Redis.from_url(redis_url(), socket_connect_timeout=2).ping()
    except Exception as exc:
        missing.append(f"Redis at {redis_url()} ({exc.__class__.__name__})")
    return missing


def exit_unless_services() -> None:
    """For a bench: print why it cannot run (JSON, as benches print) and exit 2, unless it can."""
    missing = missing_services()
    if missing:
        print(json.dumps({"error": "services missing", "missing": missing}))
        sys.exit(2)


def admin_database_url() -> str:
    """Where to create the test database: INTEGRATION_DATABASE_URL, else DATABASE_URL's server, else local."""
    if os.environ.get("INTEGRATION_DATABASE_URL"):
        return os.environ["INTEGRATION_DATABASE_URL"]
    configured = urllib.parse.urlparse(os.environ.get("DATABASE_URL", ""))
    if configured.scheme in ("postgres", "postgresql"):
        return configured._replace(path="/postgres").geturl()
    return "postgres://postgres@127.0.0.1:5432/postgres"


def redis_url() -> str:
    return os.environ.get("INTEGRATION_REDIS_URL", "redis://127.0.0.1:6379/13")


class Mosquitto:
    """A private Mosquitto on a free loopback port; ``stop()``/``start()`` keep the port."""

    def __init__(self, directory: Path):
        self.port = free_port()
        self.config = directory / "mosquitto.conf"
        # A deep per-client queue, as a production broker for the listener should have:
        # a burst faster than the listener reads waits there instead of being dropped.
        self.config.write_text(
            f"listener {self.port} 127.0.0.1\nallow_anonymous true\npersistence false\nmax_queued_messages 100000\n"
        )
        self.log = directory / "mosquitto.log"
        self.process = None

    def start(self):
        binary = shutil.which("mosquitto") or "/usr/sbin/mosquitto"
        with self.log.open("ab") as log:
            self.process = subprocess.Popen([binary, "-c", str(self.config)], stdout=log, stderr=log)
        wait_until(lambda: port_open(self.port), 5, what="mosquitto to listen")

    def stop(self):
        if self.process and self.process.poll() is None:
            self.process.kill()
            self.process.wait(5)
        wait_until(lambda: not port_open(self.port), 5, what="mosquitto to stop")

    @property
    def url(self):
        return f"mqtt://127.0.0.1:{self.port}"


class ApiClient:
    """JSON requests with a token over one HTTP/1.1 connection."""

    def __init__(self, host: str, port: int, token: str, timeout: float):
        self.connection = http.client.HTTPConnection(host, port, timeout=timeout)
        self.headers = {"Authorization": f"Token {token}", "Content-Type": "application/json"}

    def request(self, method: str, path: str, body=None):
        self.connection.request(method, path, body=json.dumps(body) if body is not None else None, headers=self.headers)
        response = self.connection.getresponse()
        payload = response.read()
        return response.status, (json.loads(payload) if payload else None)

    def close(self):
        self.connection.close()


class Platform:
    def __init__(
        self,
        testbeds: list[dict],
        *,
        env: dict | None = None,
        simulator: list[str] | None = None,
        worker: list[str] | None = None,
        web: list[str] | None = None,
        startup_wait_s: float = STARTUP_TIMEOUT_S,
    ):
        self.testbeds_spec = testbeds
        self.startup_wait_s = startup_wait_s  # for each process; a machine busy with other runs needs long
        self.extra_env = env or {}
        self.simulator_args = simulator or [
            "--airtime-scale",
            "0",
            "--report-delay",
            "0",
            "--alive-interval",
            "0",
            "--region",
            "US915",
            "--data-rate",
            "13",
        ]
        self.worker_args = worker or ["--pool=threads", "--concurrency=4"]
        self.web_args = web or []  # more uvicorn options, e.g. ["--workers", "2"]
        self.tmp = Path(tempfile.mkdtemp(prefix="vlp-it-"))
        self.processes: dict[str, subprocess.Popen] = {}
        self.run_id = secrets.token_hex(4)
        self.database = f"vlp_it_{self.run_id}"
        self.queue = f"vlp-it-{self.run_id}"  # this run's Celery queue
        self.web_port = free_port()
        self.mosquitto = Mosquitto(self.tmp)
        self.listener_id = f"vlp-it-listener-{self.run_id}"

    # --- lifecycle

    def start(self) -> Platform:
        try:
            self.mosquitto.start()
            self._create_database()
            self.env = self._environment()
            self._run([PYTHON, "manage.py", "migrate", "--noinput", "-v", "0"])
            seeded = self._run(
                [PYTHON, "manage.py", "shell", "-c", SEED],
                stdin=json.dumps({"testbeds": self.testbeds_spec, "logins": LOGINS}),
            )
            data = json.loads(seeded.split("SEED", 1)[1])
            self.token, self.staff_token, self.nodes = data["token"], data["staff_token"], data["testbeds"]
            self._spawn(
                "web",
                [
                    PYTHON,
                    "-m",
                    "uvicorn",
                    "vlp_site.asgi:application",
                    "--host",
                    "127.0.0.1",
                    "--port",
                    str(self.web_port),
                    "--lifespan",
                    "off",
                    "--no-access-log",
                    *self.web_args,
                ],
            )
            self._spawn(
                "worker",
                [
                    PYTHON,
                    "-m",
                    "celery",
                    "-A",
                    "vlp_site",
                    "worker",
                    *self.worker_args,
                    "--loglevel=WARNING",
                    "--without-gossip",
                    "--without-mingle",
                    "--without-heartbeat",
                ],
            )
            self._spawn("listener", [PYTHON, "manage.py", "mqtt_listen", "--tick", "0.5"])
            self._spawn(
                "simulator",
                [PYTHON, "-m", "simulator.network_server", "--mqtt-url", self.mosquitto.url, *self.simulator_args],
            )
            # Generous: on a loaded machine (2 cores, other suites running) each process takes
            # many seconds to import Django; a healthy start still returns as soon as it is up.
            wait_until(lambda: port_open(self.web_port), self.startup_wait_s, what="the web process")
            wait_until(self.listener_connected, self.startup_wait_s, what="the listener to connect")
            wait_until(self._worker_ready, self.startup_wait_s, what="the Celery worker")
        except Exception:
            self.stop()
            raise
        return self

    def stop(self):
        for name in ("web", "listener", "worker", "simulator"):
            process = self.processes.get(name)
            if process and process.poll() is None:
                process.send_signal(signal.SIGTERM)
        for process in self.processes.values():
            try:
                process.wait(10)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait(5)
        self.processes.clear()
        try:
            self.mosquitto.stop()
        except Exception:
            pass
        self._drop_database()
        self._forget_redis_keys()
        shutil.rmtree(self.tmp, ignore_errors=True)

    def log(self, name: str) -> str:
        path = self.tmp / f"{name}.log"
        return path.read_text(errors="replace") if path.exists() else ""

    # --- talking to it

    def api(self, method: str, path: str, body=None, *, token: str | None = None, timeout: float = 30):
        """One request on a connection of its own: ``(status, parsed JSON body)``."""
        client = self.client(token=token, timeout=timeout)
        try:
            return client.request(method, path, body)
        finally:
            client.close()

    def client(self, *, token: str | None = None, timeout: float = 30) -> ApiClient:
        """A keep-alive API client, as a portal or a script would hold one."""
        return ApiClient("127.0.0.1", self.web_port, token or self.token, timeout)

    def listener_connected(self) -> bool:
        return self.listener_state() == "connected"

    def listener_state(self) -> str | None:
        try:
            # Staff see which listener is which (members see only the state).
            status, body = self.api("GET", "/api/v1/broker/", token=self.staff_token, timeout=2)
        except OSError:
            return None
        if status != 200:
            return None
        for entry in body["listeners"]:
            if entry["client_id"] == self.listener_id:
                return entry["state"]
        return None

    def manage(self, *args: str, stdin: str | None = None) -> str:
        """Run ``manage.py`` with ``args`` in the platform's environment (its database, Redis,
        broker); its standard output. E.g. ``manage("shell", "-c", code)`` to emit trace events."""
        return self._run([PYTHON, "manage.py", *args], stdin=stdin)

    def ws_url(self, path: str) -> str:
        return f"ws://127.0.0.1:{self.web_port}{path}?token={urllib.parse.quote(self.token)}"

    @property
    def origin(self) -> str:
        return f"http://127.0.0.1:{self.web_port}"

    def alive(self, name: str) -> bool:
        return self.processes[name].poll() is None

    # --- internals

    def _environment(self) -> dict:
        admin = urllib.parse.urlparse(admin_database_url())
        database_url = admin._replace(path=f"/{self.database}").geturl()
        env = {
            **os.environ,
            "DJANGO_SETTINGS_MODULE": "vlp_site.settings",
            "DATABASE_URL": database_url,
            "REDIS_URL": redis_url(),
            "MQTT_URL": self.mosquitto.url,
            "NETWORK_SERVER": "virtual",
            "VLP_DATA_DIR": str(self.tmp / "data"),
            "SECRET_KEY": secrets.token_urlsafe(40),
            "CELERY_QUEUE": self.queue,
            "MQTT_LISTENER_CLIENT_ID": self.listener_id,
            "MQTT_RECONNECT_MAX_S": "1",
            "LOG_LEVEL": "WARNING",
            "PYTHONUNBUFFERED": "1",
            **self.extra_env,
        }
        return env

    def _run(self, argv, stdin: str | None = None) -> str:
        result = subprocess.run(argv, cwd=ROOT, env=self.env, input=stdin, capture_output=True, text=True, timeout=120)
        if result.returncode != 0:
            raise RuntimeError(f"{' '.join(argv[:3])} failed:\n{result.stdout}\n{result.stderr}")
        return result.stdout

    def _spawn(self, name: str, argv):
        log = (self.tmp / f"{name}.log").open("ab")
        self.processes[name] = subprocess.Popen(argv, cwd=ROOT, env=self.env, stdout=log, stderr=subprocess.STDOUT)

    def _worker_ready(self) -> bool:
        if self.processes["worker"].poll() is not None:
            raise RuntimeError("the worker exited:\n" + self.log("worker"))
        return b"ready" in (self.tmp / "worker.log").read_bytes() or self._celery_ping()

    def _celery_ping(self) -> bool:
        result = subprocess.run(
            [PYTHON, "-m", "celery", "-A", "vlp_site", "inspect", "ping", "--timeout", "1"],
            cwd=ROOT,
            env=self.env,
            capture_output=True,
            text=True,
            timeout=20,
        )
        return "pong" in result.stdout

    def _create_database(self):
        import psycopg

        with psycopg.connect(admin_database_url(), autocommit=True) as connection:
            connection.execute(f'CREATE DATABASE "{self.database}"')

    def _forget_redis_keys(self):
        """Drop this run's Celery queue, so the shared Redis database does not fill up run after run."""
        try:
            client = redis.Redis.from_url(redis_url(), socket_timeout=2)
            client.delete(self.queue, f"_kombu.binding.{self.queue}")
            client.close()
        except redis.RedisError:
            pass

    def _drop_database(self):
        import psycopg

        try:
            with psycopg.connect(admin_database_url(), autocommit=True) as connection:
                connection.execute(f'DROP DATABASE IF EXISTS "{self.database}" WITH (FORCE)')
        except Exception:
            pass


def downlink_json(row: dict) -> dict:
    """The ChirpStack downlink the platform must publish for a node configuration of the API."""
    return {
        "id": row["downlink_id"],
        "devEui": row["dev_eui"],
        "confirmed": False,
        "fPort": 10,
        "data": base64.b64encode(bytes.fromhex(row["payload_hex"])).decode(),
    }
