"""No API token in the logs: not in the ASGI server's access log, nor in its WebSocket handshake lines."""

import logging
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from uvicorn.logging import AccessFormatter

from vlp_site.log_redaction import REDACTED, RedactTokens, redact

ROOT = Path(__file__).resolve().parents[2]
SECRET = "0123456789abcdef0123456789abcdef01234567"


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (f"/ws/x/?token={SECRET}", f"/ws/x/?token={REDACTED}"),
        (f"/ws/x/?a=1&token={SECRET}&b=2", f"/ws/x/?a=1&token={REDACTED}&b=2"),
        (f"GET /x?access_token={SECRET} HTTP/1.1", f"GET /x?access_token={REDACTED} HTTP/1.1"),
        ("/api/v1/nodes/?page=2", "/api/v1/nodes/?page=2"),
    ],
)
def test_token_parameters_are_redacted(text, expected):
    assert redact(text) == expected


def test_a_record_keeps_its_shape_for_uvicorns_access_formatter():
    record = logging.LogRecord(
        "uvicorn.access", logging.INFO, __file__, 1, '%s - "%s %s HTTP/%s" %d',
        ("127.0.0.1:5000", "GET", f"/ws/?token={SECRET}", "1.1", 101), None,
    )  # fmt: skip
    assert RedactTokens().filter(record)
    line = AccessFormatter('%(client_addr)s - "%(request_line)s" %(status_code)s').format(record)
    assert SECRET not in line and f"token={REDACTED}" in line


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_the_real_server_logs_requests_without_their_token(tmp_path):
    import http.client

    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    env = {key: value for key, value in os.environ.items() if key not in ("DATABASE_URL", "REDIS_URL")}
    env.update(VLP_DATA_DIR=str(tmp_path), DJANGO_SETTINGS_MODULE="vlp_site.settings", LOG_LEVEL="INFO")
    # The token lookup needs its table (and nothing else).
    subprocess.run([sys.executable, "manage.py", "migrate", "authtoken", "-v0"], cwd=ROOT, env=env, check=True)
    port = _free_port()
    log = tmp_path / "server.log"
    with log.open("wb") as out:
        server = subprocess.Popen(
            [sys.executable, "-m", "uvicorn", "vlp_site.asgi:application", "--port", str(port), "--lifespan", "off"],
            cwd=ROOT, env=env, stdout=out, stderr=subprocess.STDOUT,
        )  # fmt: skip
        try:
            for _ in range(200):
                try:
                    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
                    conn.request("GET", f"/api/v1/broker/?token={SECRET}")
                    assert conn.getresponse().status == 401
                    break
                except ConnectionRefusedError:
                    time.sleep(0.05)
            with pytest.raises(InvalidStatus):  # not a member: refused, after the handshake line is logged
                connect(f"ws://127.0.0.1:{port}/ws/testbeds/lab-a/trace/?token={SECRET}", open_timeout=10)
        finally:
            server.terminate()
            server.wait(10)
    text = log.read_text()
    assert "/api/v1/broker/?token=" in text and "WebSocket /ws/testbeds/lab-a/trace/?token=" in text, text
    assert SECRET not in text
    assert text.count(f"token={REDACTED}") >= 2
