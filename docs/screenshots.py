#!/usr/bin/env python
"""Screenshots of every portal page, for the README (`make screenshots`).

Starts the whole platform on its embedded defaults (``manage.py run_platform``, as
``make run`` does) in a scratch data directory on a free port, seeds the demo testbed
with a one-off password, lets the demo nodes apply a configuration so the pages have
something to show, then drives Debian's Chromium through every page of the navigation
(and one node's page) at a desktop width and at a phone's, writing
``docs/screenshots/<page>.png`` and ``<page>-phone.png``.

Usage: docs/screenshots.py [--out docs/screenshots]
"""

from __future__ import annotations

import argparse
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
import urllib.error
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PYTHON = sys.executable
CHROMIUM = "/usr/bin/chromium"
DESKTOP = {"width": 1280, "height": 860}
PHONE = {"width": 375, "height": 740}
START_TIMEOUT_S = 90
APPLY_TIMEOUT_S = 90  # for the demo configuration to be through before the pictures
SETTLE_MS = 1500  # lets live pages receive their first pushes before the picture


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def wait_for(url: str, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            with urllib.request.urlopen(url, timeout=2) as answer:
                if answer.status == 200:
                    return
        except OSError:
            time.sleep(0.5)
    raise SystemExit(f"the platform did not answer at {url} within {timeout_s:g} s")


def manage(env: dict, *argv: str) -> str:
    return subprocess.run(
        [PYTHON, "manage.py", *argv], cwd=ROOT, env=env, check=True, capture_output=True, text=True
    ).stdout


def page_paths(env: dict) -> list[tuple[str, str]]:
    """(name, path) of every built page of the demo testbed, asked of the URL configuration itself."""
    script = (
        "import json\n"
        "from django.urls import reverse\n"
        "from nodes.models import Node\n"
        "from portal.navigation import page_urls\n"
        "node = Node.objects.filter(testbed__slug='demo').order_by('name').first()\n"
        "pages = [('home', reverse('portal:home')), *page_urls('demo').items(),\n"
        "         ('node', reverse('portal:node', kwargs={'slug': 'demo', 'dev_eui': node.dev_eui}))]\n"
        "print('PAGES' + json.dumps(pages))\n"
    )
    return json.loads(manage(env, "shell", "-c", script).split("PAGES", 1)[1])


def light_the_demo(base: str, username: str, password: str) -> None:
    """One configuration of the three demo nodes, through the API, as a user would."""
    body = json.dumps({"username": username, "password": password}).encode()
    request = urllib.request.Request(f"{base}/api/v1/auth/token/", body, {"Content-Type": "application/json"})
    with urllib.request.urlopen(request, timeout=10) as answer:
        token = json.load(answer)["token"]
    configuration = {
        "testbed": "demo",
        "modulation": "pwm",
        "nodes": ["70b3d57ed0000001", "70b3d57ed0000002", "70b3d57ed0000003"],  # seed_demo's
        "frequency_hz": 1000,
        "duty_cycle_pct": 50,
        "step": {"frequency_hz": 250},
    }
    request = urllib.request.Request(
        f"{base}/api/v1/configurations/",
        json.dumps(configuration).encode(),
        {"Content-Type": "application/json", "Authorization": f"Token {token}"},
    )
    try:
        with urllib.request.urlopen(request, timeout=10) as answer:
            created = json.load(answer)
    except urllib.error.HTTPError as error:  # the pictures are still worth taking; say why this one failed
        print(f"configuration refused ({error.code}): {error.read()[:300]!r}", file=sys.stderr)
        return
    # The gateway's duty cycle paces the downlinks (tens of seconds at EU868 DR0): wait for
    # every row to be through, so the pages show lit nodes rather than a queue.
    deadline = time.monotonic() + APPLY_TIMEOUT_S
    while time.monotonic() < deadline:
        request = urllib.request.Request(
            f"{base}/api/v1/configurations/{created['id']}/", headers={"Authorization": f"Token {token}"}
        )
        with urllib.request.urlopen(request, timeout=10) as answer:
            rows = json.load(answer)["node_configurations"]
        if all(row["state"] in ("applied", "failed") for row in rows):
            return
        time.sleep(1)
    print(f"the demo configuration was not through within {APPLY_TIMEOUT_S} s", file=sys.stderr)


def shoot(base: str, username: str, password: str, pages: list[tuple[str, str]], out: Path) -> list[str]:
    from playwright.sync_api import sync_playwright

    written = []
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox", "--disable-gpu"])
        for suffix, viewport in (("", DESKTOP), ("-phone", PHONE)):
            context = browser.new_context(viewport=viewport)
            page = context.new_page()
            page.goto(f"{base}/accounts/login/")
            page.fill("input[name=username]", username)
            page.fill("input[name=password]", password)
            page.click("button[type=submit]")
            page.wait_for_load_state("networkidle")
            for name, path in pages:
                page.goto(base + path)
                page.wait_for_load_state("load")
                page.wait_for_timeout(SETTLE_MS)
                target = out / f"{name}{suffix}.png"
                # A viewport as tall as the page: rows below the fold (content-visibility: auto)
                # are drawn only inside the viewport.
                height = page.evaluate("document.documentElement.scrollHeight")
                page.set_viewport_size({"width": viewport["width"], "height": max(viewport["height"], height)})
                page.wait_for_timeout(200)
                page.screenshot(path=str(target), full_page=True)
                page.set_viewport_size(viewport)
                written.append(str(target.relative_to(ROOT) if target.is_relative_to(ROOT) else target))
            context.close()
        browser.close()
    return written


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "screenshots")
    args = parser.parse_args()
    if not shutil.which(CHROMIUM):
        raise SystemExit(f"{CHROMIUM} is missing (apt-get install chromium)")
    args.out.mkdir(parents=True, exist_ok=True)
    data = Path(tempfile.mkdtemp(prefix="vlp-screenshots-"))
    env = {k: v for k, v in os.environ.items() if k not in ("DATABASE_URL", "REDIS_URL", "MQTT_URL")}
    env["VLP_DATA_DIR"] = str(data)
    port, username, password = free_port(), "demo", secrets.token_urlsafe(12)
    base = f"http://127.0.0.1:{port}"
    manage(env, "migrate", "--noinput")
    manage(env, "seed_demo", "--username", username, "--password", password)
    platform = subprocess.Popen(
        [PYTHON, "manage.py", "run_platform", "--port", str(port), "--airtime-scale", "0.05"],
        cwd=ROOT,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        wait_for(f"{base}/", START_TIMEOUT_S)
        light_the_demo(base, username, password)
        written = shoot(base, username, password, page_paths(env), args.out)
    finally:
        os.killpg(platform.pid, signal.SIGINT)  # as Ctrl-C in `make run`
        try:
            platform.wait(30)
        except subprocess.TimeoutExpired:
            os.killpg(platform.pid, signal.SIGKILL)
        shutil.rmtree(data, ignore_errors=True)
    print(json.dumps({"written": written}, indent=2))


if __name__ == "__main__":
    main()
