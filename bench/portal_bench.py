#!/usr/bin/env python
"""Server time of every portal page on a large testbed (portal target); prints JSON.

A scratch PostgreSQL database (SQLite with ``--sqlite``) gets one testbed of
``--nodes`` nodes (default 1 000) and ``--configurations`` configurations (default
10 000, one node each, most applied, some failed, the newest still on their way),
then every page of the portal's navigation (and one node's page) is asked
``--requests`` times by a logged-in manager through Django's test client: the time
measured is the whole request inside Django (middleware, view, queries, template),
not the network.                                               target p95 ≤ 50 ms a page

Usage: bench/portal_bench.py [--nodes N] [--configurations N] [--requests N] [--sqlite]
"""

from __future__ import annotations

import argparse
import json
import os
import secrets
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

TARGET_P95_MS = 50
APPLIED_SHARE = 0.9  # of the configurations; of the rest, half failed, half still pending
PENDING_NEWEST = 50  # the newest configurations are still on their way to their node


def scratch_database(use_sqlite: bool) -> tuple[str, callable]:
    """A database URL of this run's own, and how to drop it."""
    if use_sqlite:
        directory = tempfile.mkdtemp(prefix="vlp-portal-bench-")
        return f"sqlite:///{directory}/bench.sqlite3", lambda: None
    import psycopg

    from simulator.harness import admin_database_url

    name = f"vlp_portal_bench_{secrets.token_hex(4)}"
    with psycopg.connect(admin_database_url(), autocommit=True) as connection:
        connection.execute(f'CREATE DATABASE "{name}"')
    admin = admin_database_url()

    def drop():
        with psycopg.connect(admin, autocommit=True) as connection:
            connection.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')

    return admin.rsplit("/", 1)[0] + "/" + name, drop


def seed(node_count: int, configuration_count: int):
    import datetime as dt

    from django.contrib.auth import get_user_model
    from django.utils import timezone

    from configs import codec
    from configs.choices import Modulation, State
    from configs.models import Configuration, NodeConfiguration
    from nodes.choices import Role
    from nodes.models import Membership, Node, Testbed

    testbed = Testbed.objects.create(name="Bench hall", slug="bench-hall", application_id="bench-hall")
    manager = get_user_model().objects.create_user("bench-manager", password=secrets.token_hex(8))
    Membership.objects.create(user=manager, testbed=testbed, role=Role.MANAGER)
    side = int(node_count**0.5) + 1
    nodes = Node.objects.bulk_create(
        Node(
            testbed=testbed,
            name=f"node-{i:04d}",
            dev_eui=f"70b3d57e{i:08x}",
            x=0.5 * (i % side),
            y=0.5 * (i // side),
            battery_mv=3000 + i % 300,
        )
        for i in range(node_count)
    )
    start = timezone.now() - dt.timedelta(days=30)
    every = dt.timedelta(days=30) / configuration_count
    configurations, rows = [], []
    for i in range(configuration_count):
        node = nodes[i % node_count]
        frequency = 1000 + (i % 4000)
        configurations.append(
            Configuration(
                testbed=testbed,
                created_by=manager,
                modulation=Modulation.PWM,
                frequency_hz=frequency,
                duty_cycle_pct=50,
                node_order=[node.dev_eui],
            )
        )
    configurations = Configuration.objects.bulk_create(configurations)
    for i, configuration in enumerate(configurations):
        node = nodes[i % node_count]
        at = start + every * i
        if i >= configuration_count - PENDING_NEWEST:
            state, times = State.PUBLISHED, {"published_at": at}
        elif (i * 7919) % 100 < APPLIED_SHARE * 100:
            state, times = State.APPLIED, {"published_at": at, "sent_at": at, "applied_at": at}
        else:
            state, times = State.FAILED, {"published_at": at, "failed_at": at, "reason": "no report from node"}
        rows.append(
            NodeConfiguration(
                configuration=configuration,
                node=node,
                position=0,
                modulation=Modulation.PWM,
                frequency_hz=configuration.frequency_hz,
                duty_cycle_pct=50,
                payload=codec.encode_light(codec.PwmLight(configuration.frequency_hz, 50)),
                state=state,
                **times,
            )
        )
    NodeConfiguration.objects.bulk_create(rows, batch_size=2000)
    # The creation times are the seed's: spread them over the month, as a real history is.
    for i in range(0, configuration_count, 2000):
        batch = configurations[i : i + 2000]
        for offset, configuration in enumerate(batch):
            configuration.created_at = start + every * (i + offset)
        Configuration.objects.bulk_update(batch, ["created_at"])
    return testbed, manager, nodes


def page_urls(testbed, node) -> dict[str, str]:
    from django.urls import reverse

    from portal import navigation

    return {
        "home": reverse("portal:home"),
        **navigation.page_urls(testbed.slug),
        "node": reverse("portal:node", kwargs={"slug": testbed.slug, "dev_eui": node.dev_eui}),
    }


def measure(client, url: str, requests: int) -> dict:
    samples = []
    for i in range(requests + 3):  # three warm-up requests: template loading, first queries
        started = time.perf_counter()
        response = client.get(url)
        elapsed = (time.perf_counter() - started) * 1000
        assert response.status_code == 200, (url, response.status_code)
        if i >= 3:
            samples.append(elapsed)
    qs = statistics.quantiles(samples, n=100, method="inclusive")
    return {
        "p50_ms": round(qs[49], 2),
        "p95_ms": round(qs[94], 2),
        "max_ms": round(max(samples), 2),
        "bytes": len(response.content),
        "meets_target": qs[94] <= TARGET_P95_MS,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--nodes", type=int, default=1000)
    parser.add_argument("--configurations", type=int, default=10_000)
    parser.add_argument("--requests", type=int, default=40)
    parser.add_argument("--sqlite", action="store_true", help="a scratch SQLite file instead of PostgreSQL")
    args = parser.parse_args()
    if not args.sqlite:
        from simulator.harness import missing_services

        if any("PostgreSQL" in reason for reason in missing_services()):
            print(json.dumps({"error": "PostgreSQL is not reachable; run with --sqlite"}))
            sys.exit(2)
    url, drop = scratch_database(args.sqlite)
    os.environ["DATABASE_URL"] = url
    os.environ.setdefault("DJANGO_SETTINGS_MODULE", "vlp_site.settings")
    try:
        import django

        django.setup()
        from django.core.management import call_command
        from django.db import connection
        from django.test import Client

        call_command("migrate", "--noinput", verbosity=0)
        seeded = time.perf_counter()
        testbed, manager, nodes = seed(args.nodes, args.configurations)
        if connection.vendor == "postgresql":
            # Statistics, as autovacuum keeps them on a live database: without them the
            # planner knows nothing of the freshly bulk-inserted history.
            with connection.cursor() as cursor:
                cursor.execute("ANALYZE")
        seeded = time.perf_counter() - seeded
        client = Client(HTTP_HOST="localhost")  # a host of the default ALLOWED_HOSTS
        client.force_login(manager)
        pages = {name: measure(client, path, args.requests) for name, path in page_urls(testbed, nodes[0]).items()}
        connection.close()
    finally:
        drop()
    print(
        json.dumps(
            {
                "database": "sqlite" if args.sqlite else "postgresql",
                "nodes": args.nodes,
                "configurations": args.configurations,
                "requests_per_page": args.requests,
                "seed_s": round(seeded, 1),
                "target_p95_ms": TARGET_P95_MS,
                "pages": pages,
                "all_meet_target": all(page["meets_target"] for page in pages.values()),
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
