"""`make run`: the demo login stays the same, and run_platform starts and stops its processes in order."""

import io
import os
import signal
import socket
import sys
import threading
import time

import pytest
from django.contrib.auth import get_user_model
from django.core.management import CommandError, call_command
from honcho.printer import Printer

from nodes.management.commands import run_platform
from vlp_site import supervisor as supervisor_module
from vlp_site.embedded import answers
from vlp_site.supervisor import Supervisor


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


PY = sys.executable


def python(code: str) -> list[str]:
    return [PY, "-c", code]


def redis_broker(port: int) -> list[str]:
    return [PY, "-m", "vlp_site.embedded", "redis", "--port", str(port)]


def printed(out: io.StringIO) -> list[str]:
    """The lines printed, without honcho's time and name prefix."""
    return [line.split("| ", 1)[1] for line in out.getvalue().splitlines()]


def printed_by(out: io.StringIO, name: str) -> list[str]:
    return [line.split("| ", 1)[1] for line in out.getvalue().splitlines() if line[9:].startswith(f"{name} ")]


def supervised(*processes: tuple[str, list[str]]) -> tuple[Supervisor, io.StringIO]:
    out = io.StringIO()
    supervisor = Supervisor(Printer(out, colour=False))
    for name, argv in processes:
        supervisor.add(name, argv)
    return supervisor, out


def signal_once_printed(out: io.StringIO, text: str, signum=signal.SIGINT, timeout_s: float = 30.0) -> None:
    """Send ``signum`` to this process (as Ctrl-C would) once ``text`` is printed."""

    def watch():
        deadline = time.monotonic() + timeout_s
        while text not in out.getvalue():
            if time.monotonic() > deadline:
                return
            time.sleep(0.05)
        os.kill(os.getpid(), signum)

    threading.Thread(target=watch, daemon=True).start()


def assert_all_gone(supervisor: Supervisor) -> None:
    for child in supervisor.children.values():
        if child.popen is not None:
            assert child.returncode is not None, child.name
            with pytest.raises(ProcessLookupError):  # the whole process group
                os.killpg(child.popen.pid, 0)


def test_dependents_start_once_the_broker_answers_and_stop_before_it():
    port = free_port()
    # The dependent asks the broker at once, then exits, which stops the platform.
    ask = f"import redis; print('answer', redis.Redis(port={port}).ping())"
    supervisor, out = supervised(("redis", redis_broker(port)), ("client", python(ask)))
    with pytest.raises(CommandError, match=r"client stopped \(rc=0\), so the platform stopped"):
        run_platform.run(supervisor, {"redis": port}, ["client"], web=None)
    lines = printed(out)
    assert "answer True" in lines
    assert lines.index("client stopped (rc=0)") < lines.index(
        f"sending SIGTERM to redis (pid {supervisor.children['redis'].popen.pid})"
    )
    assert not answers("redis", port)  # stopped too
    assert_all_gone(supervisor)
    assert not any("Traceback" in line for line in lines)


def test_the_probe_tells_a_serving_broker_from_a_closed_port():
    assert not answers("mqtt", free_port())
    assert not answers("redis", free_port())


def test_ctrl_c_once_served_stops_every_process_dependents_first_and_returns_cleanly():
    redis_port, web_port = free_port(), free_port()
    web = [PY, "-m", "http.server", str(web_port), "--bind", "127.0.0.1"]
    supervisor, out = supervised(
        ("redis", redis_broker(redis_port)), ("web", web), ("idle", python("import time; time.sleep(60)"))
    )
    handler = signal.getsignal(signal.SIGINT)
    signal_once_printed(out, "Serving the platform at")
    run_platform.run(supervisor, {"redis": redis_port}, ["web", "idle"], web=("127.0.0.1", web_port))
    lines = printed(out)
    assert (
        f"Serving the platform at http://127.0.0.1:{web_port}/ (API docs: /api/docs/, admin: /admin/; Ctrl-C stops it)"
        in lines
    )
    assert supervisor.stop_requested == "SIGINT" and "SIGINT received: stopping" in lines
    last_dependent = max(lines.index("web stopped (rc=-15)"), lines.index("idle stopped (rc=-15)"))
    assert last_dependent < lines.index("redis stopped (rc=0)")
    assert not answers("redis", redis_port)
    assert_all_gone(supervisor)
    assert not any("Traceback" in line for line in lines)
    assert signal.getsignal(signal.SIGINT) is handler  # pytest's own is back


def test_each_process_has_a_session_of_its_own_so_the_terminal_signals_only_the_supervisor():
    supervisor, out = supervised(("idle", python("import time; time.sleep(60)")))
    supervisor.start(["idle"])
    try:
        pid = supervisor.children["idle"].popen.pid
        assert os.getsid(pid) == pid != os.getsid(0)
    finally:
        supervisor.stop(["idle"])
    assert_all_gone(supervisor)


def test_ctrl_c_while_the_brokers_start_starts_nothing_else():
    port = free_port()
    mute = python("print('listening soon', flush=True); import time; time.sleep(60)")
    supervisor, out = supervised(("redis", mute), ("client", python("print('started')")))
    signal_once_printed(out, "listening soon")
    run_platform.run(supervisor, {"redis": port}, ["client"], web=None)
    assert "SIGINT received: stopping" in printed(out)
    assert supervisor.children["client"].popen is None
    assert_all_gone(supervisor)


def test_a_broker_that_fails_to_start_is_named_and_nothing_else_starts():
    port = free_port()
    failing = python("import sys; print('cannot listen here'); sys.exit(3)")
    supervisor, out = supervised(("redis", failing), ("client", python("print('started')")))
    with pytest.raises(CommandError) as error:
        run_platform.run(supervisor, {"redis": port}, ["client"], web=None)
    assert str(error.value) == (
        f"The embedded redis stopped (rc=3) before it answered on port {port}; its output is above. "
        "Nothing else was started."
    )
    assert printed_by(out, "redis") == ["cannot listen here"]
    assert supervisor.children["client"].popen is None


@pytest.mark.parametrize("service, says", [("redis", "embedded Redis"), ("mqtt", "embedded MQTT broker")])
def test_an_embedded_broker_that_cannot_bind_says_so_in_one_line(service, says):
    with socket.socket() as holder:  # bound, not listening: the probe finds no broker, the broker no port
        holder.bind(("127.0.0.1", 0))
        port = holder.getsockname()[1]
        broker = [PY, "-m", "vlp_site.embedded", service, "--port", str(port)]
        supervisor, out = supervised((service, broker), ("client", python("print('started')")))
        with pytest.raises(CommandError, match=rf"The embedded {service} stopped \(rc=1\) before it answered"):
            run_platform.run(supervisor, {service: port}, ["client"], web=None)
    (said,) = printed_by(out, service)
    assert said.startswith(f"{says}: cannot serve on 127.0.0.1:{port}: [Errno 98]")
    assert supervisor.children["client"].popen is None


def test_a_broker_that_never_answers_times_out_and_is_stopped(monkeypatch):
    monkeypatch.setattr(run_platform, "START_TIMEOUT_S", 1.0)
    port = free_port()
    supervisor, out = supervised(
        ("mqtt", python("import time; time.sleep(60)")), ("client", python("print('started')"))
    )
    with pytest.raises(CommandError, match=rf"The embedded mqtt did not answer on port {port} within 1 s"):
        run_platform.run(supervisor, {"mqtt": port}, ["client"], web=None)
    assert "mqtt stopped (rc=-15)" in printed(out)
    assert supervisor.children["client"].popen is None
    assert_all_gone(supervisor)


def test_a_process_that_ignores_sigterm_is_killed(monkeypatch):
    monkeypatch.setattr(supervisor_module, "KILL_WAIT_S", 1.0)
    stubborn = python(
        "import signal, time; signal.signal(signal.SIGTERM, signal.SIG_IGN); print('ignoring', flush=True); "
        "time.sleep(60)"
    )
    supervisor, out = supervised(("stubborn", stubborn))
    supervisor.start(["stubborn"])
    assert supervisor.wait_for(lambda: "ignoring" in out.getvalue(), timeout_s=30)
    supervisor.stop(["stubborn"])
    lines, pid = printed(out), supervisor.children["stubborn"].popen.pid
    assert lines.index(f"sending SIGTERM to stubborn (pid {pid})") < lines.index(
        f"sending SIGKILL to stubborn (pid {pid})"
    )
    assert "stubborn stopped (rc=-9)" in lines
    assert_all_gone(supervisor)


def test_a_second_ctrl_c_kills_what_is_still_stopping():
    stubborn = python(
        "import signal, time; signal.signal(signal.SIGTERM, signal.SIG_IGN); print('ignoring', flush=True); "
        "time.sleep(60)"
    )
    supervisor, out = supervised(("stubborn", stubborn))
    signal_once_printed(out, "ignoring")
    signal_once_printed(out, "sending SIGTERM to stubborn", signal.SIGTERM)
    started = time.monotonic()
    run_platform.run(supervisor, {}, ["stubborn"], web=None)
    assert time.monotonic() - started < supervisor_module.KILL_WAIT_S  # not the SIGKILL of the wait
    pid = supervisor.children["stubborn"].popen.pid
    assert printed(out)[-3:] == [
        "SIGTERM received again",
        f"sending SIGKILL to stubborn (pid {pid})",
        "stubborn stopped (rc=-9)",
    ]
    assert_all_gone(supervisor)


class _GoneTerminal(io.StringIO):
    def write(self, text):
        raise BrokenPipeError(32, "Broken pipe")


def test_a_terminal_that_goes_away_leaves_no_process_running():
    port = free_port()
    supervisor = Supervisor(Printer(_GoneTerminal(), colour=False))
    supervisor.add("redis", redis_broker(port))
    supervisor.add("client", python("import time; time.sleep(1)"))
    with pytest.raises(CommandError, match="client stopped"):
        run_platform.run(supervisor, {"redis": port}, ["client"], web=None)
    assert_all_gone(supervisor)
    assert not answers("redis", port)


@pytest.fixture
def embedded_ports(settings, monkeypatch):
    monkeypatch.delenv("REDIS_URL", raising=False)
    monkeypatch.delenv("MQTT_URL", raising=False)
    settings.EMBEDDED_REDIS_PORT, settings.EMBEDDED_MQTT_PORT = free_port(), free_port()
    settings.MQTT_URL = f"mqtt://127.0.0.1:{settings.EMBEDDED_MQTT_PORT}"
    settings.NETWORK_SERVER = "virtual"
    return settings


def test_the_command_lists_its_processes_brokers_first(db, embedded_ports):
    out = io.StringIO()
    call_command("run_platform", "--dry-run", "--port", "8123", stdout=out)
    names = [line.split(":", 1)[0].strip() for line in out.getvalue().splitlines()]
    assert names == ["redis", "mqtt", "network-server", "web", "worker", "listener"]
    assert f"vlp_site.embedded redis --port {embedded_ports.EMBEDDED_REDIS_PORT}" in out.getvalue()
    assert f"--mqtt-url mqtt://127.0.0.1:{embedded_ports.EMBEDDED_MQTT_PORT}" in out.getvalue()
    assert "--host 127.0.0.1 --port 8123" in out.getvalue()


def test_the_command_refuses_a_taken_broker_port(db, embedded_ports):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", embedded_ports.EMBEDDED_MQTT_PORT))
        taken.listen()
        with pytest.raises(CommandError, match=f"Port {embedded_ports.EMBEDDED_MQTT_PORT} for the embedded mqtt"):
            call_command("run_platform", stdout=io.StringIO())
