"""Embedded stand-ins for Redis and an MQTT broker, for ``manage.py run_platform`` with nothing installed.

``python -m vlp_site.embedded mqtt --port 11883`` runs amqtt (an MQTT 3.1.1 broker in
Python); ``python -m vlp_site.embedded redis --port 16379`` runs fakeredis's TCP server
(the Redis protocol in Python, with Lua for Channels). Both keep everything in memory
and listen on loopback only. They are for one developer's machine: production sets
``REDIS_URL`` and ``MQTT_URL`` to real servers. ``answers()`` tells whether one serves.
"""

from __future__ import annotations

import argparse
import asyncio
import logging
import signal
import socket
import threading


def run_mqtt(host: str, port: int) -> None:
    from amqtt.broker import Broker
    from amqtt.errors import BrokerError

    config = {
        "listeners": {"default": {"type": "tcp", "bind": f"{host}:{port}"}},
        "plugins": {"amqtt.plugins.authentication.AnonymousAuthPlugin": {"allow_anonymous": True}},
    }

    async def serve():
        broker = Broker(config)
        # amqtt logs a failed start with its traceback, twice; one line says it (run_platform names the broker).
        start_log = logging.getLogger("amqtt.broker")
        level, start_log.level = start_log.level, logging.CRITICAL
        try:
            await broker.start()
        except BrokerError as error:
            raise SystemExit(
                f"embedded MQTT broker: cannot serve on {host}:{port}: {error.__cause__ or error}"
            ) from None
        finally:
            start_log.setLevel(level)
        stop = asyncio.Event()
        loop = asyncio.get_running_loop()
        for signum in (signal.SIGTERM, signal.SIGINT):
            loop.add_signal_handler(signum, stop.set)
        logging.getLogger("vlp.embedded").info("embedded MQTT broker on %s:%s", host, port)
        await stop.wait()
        await broker.shutdown()

    asyncio.run(serve())


def redis_server(host: str, port: int):
    """fakeredis's TCP server, answering a command's error as Redis does.

    fakeredis (2.40) closes the connection after any command that fails, such as
    the EVALSHA of a script it has not seen yet: Celery's first connection then
    died with "Connection closed by server" and was made again. Redis answers the
    error (``NOSCRIPT``) and keeps the connection; so does this server.
    """
    import redis
    from fakeredis import TcpFakeServer
    from fakeredis._clients._tcp_server import TCPFakeRequestHandler

    class Handler(TCPFakeRequestHandler):
        def setup(self):
            super().setup()
            client = self.current_client
            if getattr(client, "answers_errors", False):
                return
            read_response = client.read_response

            def read_response_or_error(*args, **kwargs):
                try:
                    return read_response(*args, **kwargs)
                except redis.exceptions.ResponseError as error:
                    return error  # written to the client as an error reply

            client.read_response = read_response_or_error
            client.answers_errors = True

    server = TcpFakeServer((host, port), server_type="redis")
    server.RequestHandlerClass = Handler
    return server


def run_redis(host: str, port: int) -> None:
    try:
        server = redis_server(host, port)
    except OSError as error:
        raise SystemExit(f"embedded Redis: cannot serve on {host}:{port}: {error}") from None
    server.daemon_threads = True
    stop = threading.Event()
    for signum in (signal.SIGTERM, signal.SIGINT):
        signal.signal(signum, lambda *_: stop.set())
    threading.Thread(target=server.serve_forever, daemon=True).start()
    logging.getLogger("vlp.embedded").info("embedded Redis on %s:%s", host, port)
    while not stop.wait(0.5):
        pass
    server.shutdown()
    server.server_close()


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
#: How long the probe waits for a connection and for the answer.
PROBE_TIMEOUT_S = 0.5


def answers(service: str, port: int, host: str = "127.0.0.1") -> bool:
    """Whether the embedded ``service`` (``redis`` or ``mqtt``) on ``port`` serves."""
    request, answer, goodbye = _PROBES[service]
    try:
        with socket.create_connection((host, port), timeout=PROBE_TIMEOUT_S) as sock:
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


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(prog="python -m vlp_site.embedded")
    parser.add_argument("service", choices=("mqtt", "redis"))
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, required=True)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    logging.getLogger("amqtt").setLevel(logging.WARNING)
    logging.getLogger("transitions").setLevel(logging.WARNING)
    (run_mqtt if args.service == "mqtt" else run_redis)(args.host, args.port)


if __name__ == "__main__":
    main()
