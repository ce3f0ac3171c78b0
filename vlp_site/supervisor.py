"""Commands run side by side on one terminal, started and stopped in stages (``manage.py run_platform``).

Each command runs in a session of its own, so a Ctrl-C at the terminal reaches only
the supervisor, which then stops the stages in the order the caller names (the
embedded brokers after their clients). Output is prefixed per process in honcho's
format (its public ``Printer``).

Why not honcho's ``Manager``: it stops every process at once, and a SIGINT or
SIGTERM that arrives while its ``loop()`` is still starting the processes (before
each has reported its pid) raises ``KeyError: 'pid'`` in its signal handler and
leaves them running (honcho 2.0.0).
"""

from __future__ import annotations

import contextlib
import datetime
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass

from honcho.colour import get_colours
from honcho.printer import Message, Printer

#: How long a process may take to exit after SIGTERM before it gets SIGKILL.
KILL_WAIT_S = 5.0
#: How often the supervisor looks at what it waits for.
POLL_S = 0.1
SYSTEM_NAME = "system"
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


@dataclass
class Child:
    name: str
    argv: list[str]
    env: dict[str, str] | None
    cwd: str | None
    colour: str
    popen: subprocess.Popen | None = None
    returncode: int | None = None

    @property
    def running(self) -> bool:
        return self.popen is not None and self.returncode is None


class Supervisor:
    def __init__(self, printer: Printer | None = None):
        self.printer = printer if printer is not None else Printer(sys.stdout)
        self.printer.width = len(SYSTEM_NAME)
        self.children: dict[str, Child] = {}
        self.first_exit: Child | None = None  # the first process that stopped (not asked to)
        self.stop_requested: str | None = None  # the name of the signal that asked for a stop
        self._signals: list[str] = []  # received by the handler, reported by the loop
        self._events: queue.Queue = queue.Queue()  # (child, line) and (child, None) once it exited
        self._colours = get_colours()

    def add(self, name: str, argv: list[str], env: dict[str, str] | None = None, cwd: str | None = None) -> None:
        assert name not in self.children and name != SYSTEM_NAME, name
        self.children[name] = Child(name, argv, env, cwd, next(self._colours))
        self.printer.width = max(self.printer.width, len(name))

    # --- output

    def say(self, text: str, name: str = SYSTEM_NAME, colour: str | None = None) -> None:
        # A terminal or pipe that went away (`make run | tee`, and tee got the Ctrl-C) must
        # not stop the supervisor halfway: the processes are still stopped in order.
        if self.printer is None:
            return
        try:
            self.printer.write(Message("line", text, datetime.datetime.now(), name, colour))
        except OSError:
            self.printer = None

    # --- signals

    @contextlib.contextmanager
    def signals(self):
        """SIGINT, SIGTERM and SIGHUP (the terminal closed) ask for a stop, a second one for SIGKILL now;
        the previous handlers come back after."""

        def on_signal(signum, _frame):
            # Only recorded here: printing from a handler could re-enter a write in progress.
            self._signals.append(signal.Signals(signum).name)

        previous = {signum: signal.signal(signum, on_signal) for signum in STOP_SIGNALS}
        try:
            yield self
        finally:
            for signum, handler in previous.items():
                signal.signal(signum, handler)

    @property
    def stopping(self) -> bool:
        """Whether a signal asked for a stop or a process exited: the platform goes down."""
        return self.stop_requested is not None or self.first_exit is not None

    # --- starting and watching

    def start(self, names: Iterable[str]) -> None:
        for name in names:
            child = self.children[name]
            child.popen = subprocess.Popen(
                child.argv,
                env=child.env,
                cwd=child.cwd,
                stdin=subprocess.DEVNULL,
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                start_new_session=True,  # its own process group: the terminal's Ctrl-C is ours to pass on
            )
            self.say(f"{name} started (pid={child.popen.pid})")
            threading.Thread(target=self._read, args=(child, child.popen), daemon=True, name=name).start()

    def _read(self, child: Child, popen: subprocess.Popen) -> None:
        for line in popen.stdout:
            self._events.put((child, line))
        popen.stdout.close()
        popen.wait()
        self._events.put((child, None))

    def pump(self, timeout_s: float) -> None:
        """Print what the processes wrote and note which exited, waiting up to ``timeout_s`` for the first
        (and back after ``POLL_S`` more however much they write, so a stop is never starved)."""
        until = time.monotonic() + timeout_s + POLL_S
        while time.monotonic() < until:
            while self._signals:
                name = self._signals.pop(0)
                self.say(f"{name} received: stopping" if self.stop_requested is None else f"{name} received again")
                if self.stop_requested is None:
                    self.stop_requested = name
                else:
                    self._kill_running()
            try:
                child, line = self._events.get(timeout=timeout_s)
            except queue.Empty:
                return
            timeout_s = 0.0
            if line is not None:
                self.say(line, child.name, child.colour)
                continue
            child.returncode = child.popen.returncode
            self.say(f"{child.name} stopped (rc={child.returncode})")
            if self.first_exit is None and self.stop_requested is None:
                self.first_exit = child

    def wait_for(self, check: Callable[[], bool], timeout_s: float) -> bool:
        """Watch the processes until ``check()`` holds (True), or until the platform stops or ``timeout_s``
        is over (False)."""
        deadline = time.monotonic() + timeout_s
        wait_s = 0.0  # a signal or an exit already received counts before the first check
        while True:
            self.pump(wait_s)
            wait_s = POLL_S
            if self.stopping:
                return False
            if check():
                return True
            if time.monotonic() > deadline:
                return False

    def wait(self) -> None:
        """Watch the processes until a signal asks for a stop or one of them exits."""
        while not self.stopping:
            self.pump(POLL_S)

    # --- stopping

    def stop(self, names: Iterable[str]) -> None:
        """SIGTERM to the process groups of ``names``, SIGKILL to what outlives it by ``KILL_WAIT_S``,
        and back once all of them have exited."""
        stage = [self.children[name] for name in names if self.children[name].running]
        for child in stage:
            self.say(f"sending SIGTERM to {child.name} (pid {child.popen.pid})")
            self._signal_group(child, signal.SIGTERM)
        deadline = time.monotonic() + KILL_WAIT_S
        while any(child.running for child in stage):
            self.pump(POLL_S)
            if time.monotonic() > deadline:
                self._kill_running(stage)
                deadline = float("inf")

    def _kill_running(self, children: Iterable[Child] | None = None) -> None:
        for child in children if children is not None else self.children.values():
            if child.running:
                self.say(f"sending SIGKILL to {child.name} (pid {child.popen.pid})")
                self._signal_group(child, signal.SIGKILL)

    @staticmethod
    def _signal_group(child: Child, signum: int) -> None:
        with contextlib.suppress(ProcessLookupError, PermissionError):  # already gone
            os.killpg(child.popen.pid, signum)
