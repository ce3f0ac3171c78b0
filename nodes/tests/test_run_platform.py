"""`make run`: the demo login stays the same, and run_platform starts and stops its processes in order."""

import io
import os
import signal
import socket
import sys
import threading

import pytest
from django.contrib.auth import get_user_model
from django.core.management import call_command
from honcho.printer import Printer

from nodes.management.commands.run_platform import StagedManager, broker_answers


@pytest.fixture
def data_dir(db, settings, tmp_path):
    settings.DATA_DIR = tmp_path
    return tmp_path


def seed(*args) -> str:
    out = io.StringIO()
    call_command("seed_demo", *args, stdout=out)
    return out.getvalue()


def printed_password(output: str) -> str:
    (line,) = [line for line in output.splitlines() if line.startswith("Demo login")]
    return line.rsplit("password ", 1)[1].strip("'")


def test_the_demo_password_is_made_once_and_printed_on_every_run(data_dir):
    first = printed_password(seed())
    assert printed_password(seed()) == first
    assert get_user_model().objects.get(username="demo").check_password(first)
    assert (data_dir / "demo-password").read_text().strip() == first
    assert (data_dir / "demo-password").stat().st_mode & 0o077 == 0  # the owner's only


def test_a_password_the_user_gave_the_demo_account_is_kept(data_dir):
    seed()
    user = get_user_model().objects.get(username="demo")
    user.set_password("mine-and-only-mine")
    user.save()
    output = seed()
    assert "with the password you gave it" in output
    assert get_user_model().objects.get(username="demo").check_password("mine-and-only-mine")


def test_a_password_given_to_seed_demo_is_set_and_kept_but_not_stored(data_dir):
    made = printed_password(seed())
    assert printed_password(seed("--password", "chosen-pass-1")) == "chosen-pass-1"
    assert "with the password you gave it" in seed()
    assert get_user_model().objects.get(username="demo").check_password("chosen-pass-1")
    assert (data_dir / "demo-password").read_text().strip() == made  # DATA_DIR untouched by --password


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def test_dependents_start_once_the_broker_answers_and_stop_before_it(tmp_path):
    port = free_port()
    out = io.StringIO()
    manager = StagedManager({"redis": port}, printer=Printer(out, colour=False))
    python = sys.executable
    manager.add_process("redis", f"{python} -m vlp_site.embedded redis --port {port}")
    # The dependent asks the broker at once, then exits, which stops the platform.
    ask = f"import redis; print('answer', redis.Redis(port={port}).ping())"
    manager.add_process("client", f'{python} -c "{ask}"')
    manager.loop()
    lines = [line.split("| ", 1)[1] for line in out.getvalue().splitlines()]
    assert "answer True" in lines
    assert lines.index("client stopped (rc=0)") < lines.index(
        f"sending SIGTERM to redis (pid {manager._processes['redis']['pid']})"
    )
    assert not broker_answers("redis", port)  # stopped too
    assert not any("Traceback" in line for line in lines)


def test_the_probe_tells_a_serving_broker_from_a_closed_port():
    assert not broker_answers("mqtt", free_port())


class _GoneTerminal(io.StringIO):
    def write(self, text):
        raise BrokenPipeError(32, "Broken pipe")


@pytest.fixture
def own_signal_handlers():
    # The manager installs SIGINT and SIGTERM handlers, as honcho does; give pytest its own back.
    previous = {signum: signal.getsignal(signum) for signum in (signal.SIGINT, signal.SIGTERM)}
    yield
    for signum, handler in previous.items():
        signal.signal(signum, handler)


def staged(port: int, dependent: str, printer) -> StagedManager:
    manager = StagedManager({"redis": port}, printer=printer)
    manager.add_process("redis", f"{sys.executable} -m vlp_site.embedded redis --port {port}")
    manager.add_process("client", f'{sys.executable} -c "{dependent}"')
    return manager


def test_ctrl_c_stops_every_process_dependents_first_and_exits_cleanly(own_signal_handlers):
    port = free_port()
    out = io.StringIO()
    manager = staged(port, "import time; time.sleep(60)", Printer(out, colour=False))
    threading.Timer(3.0, os.kill, (os.getpid(), signal.SIGINT)).start()
    manager.loop()
    lines = [line.split("| ", 1)[1] for line in out.getvalue().splitlines()]
    assert manager.stopped_on_request
    assert "SIGINT received: stopping" in lines
    assert lines.index("client stopped (rc=-15)") < lines.index("redis stopped (rc=-15)")
    assert not broker_answers("redis", port)


def test_a_terminal_that_goes_away_leaves_no_process_running(own_signal_handlers):
    port = free_port()
    manager = staged(port, "import time; time.sleep(1)", Printer(_GoneTerminal(), colour=False))
    manager.loop()
    assert all("returncode" in entry for entry in manager._processes.values())
    assert not broker_answers("redis", port)
