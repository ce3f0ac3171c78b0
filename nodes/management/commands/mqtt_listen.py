"""``manage.py mqtt_listen``: the listener process.

Subscribes to the events of every testbed's application in the network server
and turns each into state through ``nodes.uplinks.handle_message``; between
messages it runs the periodic jobs other apps registered (delivery timeouts and
sweeps), refreshes its subscriptions when testbeds change and records its broker
connection state. Messages arrive on paho's network thread and wait in a queue;
the main thread handles them in batches (one transaction, a savepoint per handler). On
SIGTERM or SIGINT it finishes the batch it has and exits. When it finds that the broker
lost its session (after a broker restart, crash or fail-over: events published before
its resubscription went to no one), it runs the jobs other apps registered for that
(``uplinks.register_session_lost``) once ``LISTENER_SESSION_LOSS_GRACE_S`` has passed,
so that events that were only late are not taken for lost. While it is disconnected, and
until it knows the broker kept its session or those jobs ran, the periodic jobs wait: the
timeouts must not fail a row whose event the outage dropped or holds back. Tests drive it through
its small methods (``handle_payload``, ``process``, ``tick``…) without a loop.
"""

from __future__ import annotations

import datetime as dt
import logging
import queue
import signal
import socket
import sys
import time

from django.conf import settings
from django.core.management.base import BaseCommand
from django.db import close_old_connections as _close_old_connections
from django.db import connection, transaction

from nodes import uplinks
from nodes.models import Testbed
from nodes.network_servers import NetworkServerError, get_network_server
from nodes.network_servers.ids import application_id_problem
from vlp_site.mqtt import connection as mqtt_connection
from vlp_site.mqtt import status
from vlp_site.trace.choices import Level
from vlp_site.trace.services import emit

logger = logging.getLogger("vlp.listener")

HEARTBEAT_S = 5.0


def close_old_connections():
    # Drop a broken or expired database connection between batches (never inside a
    # transaction: tests run the listener's methods inside theirs).
    if not connection.in_atomic_block:
        _close_old_connections()


REFRESH_S = 30.0


class Command(BaseCommand):
    help = "Listen to the network server's MQTT events and turn them into state (runs until SIGTERM)."

    def add_arguments(self, parser):
        parser.add_argument("--tick", type=float, default=None, help="Seconds between periodic jobs.")
        parser.add_argument("--max-batch", type=int, default=200, help="Messages handled per transaction.")
        parser.add_argument("--client-id", default=None, help="MQTT client id (default MQTT_LISTENER_CLIENT_ID).")

    def handle(self, *args, tick=None, max_batch=200, client_id=None, **options):
        self.setup(tick=tick, max_batch=max_batch, client_id=client_id)
        # paho's network thread reads one packet each time it gets the GIL; with the
        # default 5 ms switch interval a busy main thread would hold it to ~200 messages/s.
        sys.setswitchinterval(0.0005)
        signal.signal(signal.SIGTERM, self.on_signal)
        signal.signal(signal.SIGINT, self.on_signal)
        self.connect()
        self.stdout.write(f"Listening to {self.connection.address.display} as {self.client_id}.")
        try:
            while not self.stopping:
                self.step()
        finally:
            self.shutdown()
        self.stdout.write("Listener stopped.")

    # --- set-up and tear-down

    def setup(self, *, tick=None, max_batch=200, client_id=None, network_server=None):
        self.tick_s = tick if tick is not None else settings.LISTENER_TICK_S
        self.max_batch = max_batch
        self.client_id = client_id or settings.MQTT_LISTENER_CLIENT_ID or f"vlp-listener-{socket.gethostname()}"
        self.network_server = network_server or get_network_server()
        self.inbox: queue.Queue = queue.Queue()
        self.stopping = False
        self.handles: dict[str, int] = {}
        self.connection = None
        self.broker_state = ("starting", time.time(), "")
        self.counts: dict[str, int] = {}
        self.nodes = uplinks.NodeCache()
        self._next_tick = self._next_heartbeat = self._next_refresh = 0.0
        # (resubscribed at, when to run the session-lost jobs) after the broker lost our session
        self.session_lost: tuple[float, float] | None = None
        # While the events of the broker's outage may still come (until the session is
        # found kept, or the session-lost jobs ran), the periodic jobs (timeouts) wait:
        # a row must not fail "no report" for a report the outage dropped or delays.
        self.holding = False

    def connect(self):
        # A persistent session: events published while we restart wait for us in the broker.
        self.connection = mqtt_connection.connection_from_settings(
            client_id=self.client_id, clean_session=False, on_state=self.on_state, on_session=self.on_session
        )
        self.refresh_subscriptions()
        self.connection.start()

    def shutdown(self):
        if self.connection is not None:
            self.connection.stop()
        # Whatever arrived before the disconnect is still handled.
        self.process(self.drain(block=False))
        self.broker_state = ("stopped", time.time(), "")
        self.heartbeat()

    def on_signal(self, signum, frame):
        logger.info("signal %s: finishing the current batch, then exiting", signum)
        self.stopping = True

    # --- paho's thread: only hand things over

    def on_message(self, message):
        self.inbox.put(("message", message))

    def on_state(self, state, since, detail):
        if state != mqtt_connection.CONNECTED:
            self.holding = True
        self.inbox.put(("state", (state, since, detail)))

    def on_session(self, present, since):
        self.inbox.put(("session", (present, since)))

    # --- the main loop

    def step(self):
        self.process(self.drain(block=True))
        now = time.monotonic()
        if now >= self._next_tick and not self.holding:
            self._next_tick = now + self.tick_s
            self.tick()
        if now >= self._next_heartbeat:
            self._next_heartbeat = now + HEARTBEAT_S
            self.heartbeat()
        if now >= self._next_refresh:
            self._next_refresh = now + REFRESH_S
            self.refresh_subscriptions()
        if self.session_lost is not None and now >= self.session_lost[1]:
            self.recover_lost_session()

    def drain(self, *, block: bool) -> list:
        items = []
        try:
            items.append(self.inbox.get(timeout=min(self.tick_s, 0.5)) if block else self.inbox.get_nowait())
            while len(items) < self.max_batch:
                items.append(self.inbox.get_nowait())
        except queue.Empty:
            pass
        return items

    def process(self, items):
        """Handle a batch in one transaction (a savepoint per message); on a database error, one by one."""
        if not items:
            return
        close_old_connections()
        try:
            with transaction.atomic():
                for item in items:
                    self.process_item(item)
        except Exception:
            logger.exception("batch of %d failed; handling its messages one by one", len(items))
            close_old_connections()
            for item in items:
                try:
                    self.process_item(item)
                except Exception:
                    logger.exception("could not handle %r", item[0])

    def process_item(self, item):
        kind, value = item
        if kind == "state":
            self.broker_state_changed(*value)
        elif kind == "session":
            self.session_changed(*value)
        else:
            # handle_message runs each handler in its own savepoint.
            self.handle_payload(value.topic, value.payload)

    def handle_payload(self, topic: str, payload: bytes) -> uplinks.Outcome:
        try:
            outcome = uplinks.handle_message(topic, payload, network_server=self.network_server, nodes=self.nodes)
        except Exception:
            logger.exception("error handling a message on %s", topic[:200])
            raise
        self.counts[outcome.status] = self.counts.get(outcome.status, 0) + 1
        return outcome

    def tick(self):
        for job in uplinks.periodic_jobs():
            try:
                job()
            except Exception:
                logger.exception("periodic job %s failed", getattr(job, "__name__", job))
            finally:
                close_old_connections()

    def session_changed(self, present: bool, since: float):
        """The resubscription is acknowledged; without the old session, events may have been lost."""
        if present:  # the broker kept what came for us meanwhile: it is on its way
            if self.session_lost is None and (self.connection is None or self.connection.connected):
                self.holding = False
            return
        # After a second loss within the grace, the later resubscription bounds both.
        self.session_lost = (since, time.monotonic() + settings.LISTENER_SESSION_LOSS_GRACE_S)
        self.holding = True
        logger.warning(
            "the broker had no session for %s: events before %s may be lost; recovering in %g s",
            self.client_id,
            time.strftime("%H:%M:%S", time.localtime(since)),
            settings.LISTENER_SESSION_LOSS_GRACE_S,
        )

    def recover_lost_session(self):
        since, _ = self.session_lost
        self.session_lost = None
        self.holding = self.connection is not None and not self.connection.connected  # gone again meanwhile
        before = dt.datetime.fromtimestamp(since, tz=dt.UTC)
        for job in uplinks.session_lost_jobs():
            try:
                job(before)
            except Exception:
                logger.exception("session-lost job %s failed", getattr(job, "__name__", job))
            finally:
                close_old_connections()

    def heartbeat(self):
        state, since, detail = self.broker_state
        try:
            status.record(self.client_id, state=state, since=since, detail=detail)
        except Exception as exc:  # the shared cache may be gone first when everything stops
            logger.warning("could not record the listener's state: %s", exc)

    # --- subscriptions and the broker's state

    def wanted_filters(self) -> set[str]:
        share = settings.MQTT_LISTENER_SHARE_GROUP
        filters = set()
        for testbed in Testbed.objects.all():
            try:
                application_id = self.network_server.application_id(testbed)
            except NetworkServerError:
                continue
            problem = application_id_problem(application_id, self.network_server.name)
            if problem:  # a row saved before ids were validated: never a filter of ours
                logger.warning("testbed %s: application id %r skipped: %s", testbed.slug, application_id, problem)
                continue
            for topic_filter in self.network_server.event_filters(application_id):
                filters.add(f"$share/{share}/{topic_filter}" if share else topic_filter)
        return filters

    def refresh_subscriptions(self):
        if self.connection is None:
            return
        try:
            wanted = self.wanted_filters()
        except Exception:
            logger.exception("could not read the testbeds to subscribe to")
            return
        finally:
            close_old_connections()
        for topic_filter in sorted(set(self.handles) - wanted):
            self.connection.unsubscribe(self.handles.pop(topic_filter))
        for topic_filter in sorted(wanted - set(self.handles)):
            try:
                self.handles[topic_filter] = self.connection.subscribe(topic_filter, self.on_message, qos=1)
            except ValueError as exc:  # one bad filter must not stop the others, or the listener
                logger.error("could not subscribe to %r: %s", topic_filter, exc)

    def broker_state_changed(self, state, since, detail):
        previous = self.broker_state[0]
        self.broker_state = (state, since, detail)
        self.heartbeat()
        if state == previous:
            return
        address = self.connection.address.display if self.connection else settings.MQTT_URL
        if state == mqtt_connection.CONNECTED:
            message, level = f"Listener connected to the MQTT broker {address}.", Level.INFO
        elif detail == mqtt_connection.STOPPED:
            message, level = f"Listener disconnected from the MQTT broker {address}: it is stopping.", Level.INFO
        else:
            message = f"Listener lost the MQTT broker {address}{f' ({detail})' if detail else ''}; reconnecting."
            level = Level.WARNING
        for testbed in Testbed.objects.all():
            emit(testbed, f"broker.{state}", message, level=level, data={"state": state, "client_id": self.client_id})
