"""The trace page under a flood: does a browser showing it keep up with 200 events a second? Prints JSON.

Starts the whole platform (``simulator.harness.Platform``), logs a real Chromium in and opens
the testbed's trace page, then emits ``--rate`` trace events a second for ``--seconds``
seconds through ``vlp_site.trace.services.emit`` in a process of the platform's environment
(``manage.py shell``; ``--batch`` events per ``emit_many``, one INSERT and one push, as
the platform emits a configuration's events; each a frame of its own to the browser). It
reports how many events the page received of those emitted (by id: none may be lost), how
many rows the table kept (at most ``MAX_ROWS``), whether the newest one is on top, and the
longest main-thread task the page had meanwhile (PerformanceObserver ``longtask``, which
reports tasks over 50 ms; target: none over 100 ms), beside the same page's long tasks
while idle for as long (what a busy machine alone costs it).

Needs PostgreSQL, Redis, the mosquitto binary and Debian's Chromium (/usr/bin/chromium).
Run: ``.venv/bin/python bench/portal_trace_bench.py [--rate 200] [--seconds 5]``.
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from playwright.sync_api import sync_playwright  # noqa: E402

from simulator.harness import Platform, exit_unless_services  # noqa: E402

SLUG = "bench-trace"
CHROMIUM = "/usr/bin/chromium"
KIND = "bench.flood"
LONG_TASK_TARGET_MS = 100

EMITTER = r"""
import json, time
from nodes.models import Testbed
from vlp_site.trace.services import Event, emit_many
testbed = Testbed.objects.get(slug=%(slug)r)
rate, total, batch = %(rate)r, %(total)r, %(batch)r
ids = []
start = time.monotonic()
for first in range(0, total, batch):
    wait = start + first / rate - time.monotonic()
    if wait > 0:
        time.sleep(wait)
    events = [Event(%(kind)r, f"flood event {i} <b>not markup</b>", data={"i": i})
              for i in range(first, min(first + batch, total))]
    ids.extend(row.pk for row in emit_many(testbed, events))
took = time.monotonic() - start
print("EMITTED" + json.dumps({"ids": ids, "seconds": took}))
"""

# Before any script of the page: count every flood event the page's link hands out, and
# keep the long tasks of the main thread.
PAGE_PROBE = """
window.__flood = new Set();
window.__longtasks = [];
document.addEventListener("vlp:live", (e) => { window.__live = Boolean(e.detail && e.detail.connected); });
document.addEventListener("vlp:trace", (e) => {
  if (e.detail && e.detail.kind === "KIND") window.__flood.add(e.detail.id);
});
try {
  new PerformanceObserver((list) => { for (const entry of list.getEntries()) window.__longtasks.push(entry.duration); })
    .observe({ type: "longtask", buffered: true });
} catch (error) { window.__longtasks = null; }
""".replace("KIND", KIND)


def main_thread_ms(cdp) -> dict[str, float]:
    """Chromium's running totals of the page's main-thread time (CDP Performance.getMetrics), in ms."""
    metrics = {m["name"]: m["value"] for m in cdp.send("Performance.getMetrics")["metrics"]}
    names = {
        "TaskDuration": "tasks",
        "ScriptDuration": "script",
        "LayoutDuration": "layout",
        "RecalcStyleDuration": "style",
    }
    return {label: metrics.get(name, 0.0) * 1000 for name, label in names.items()}


def long_tasks(page) -> list[float] | None:
    """The page's long tasks since the last call (ms), and forget them."""
    return page.evaluate("window.__longtasks && window.__longtasks.splice(0)")


def run(rate: int, seconds: float, batch: int, on: str) -> dict:
    total = int(rate * seconds)
    platform = Platform([{"slug": SLUG, "nodes": 1, "eui_prefix": "70b3d57efe"}], startup_wait_s=90).start()
    try:
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox", "--disable-gpu"])
            page = browser.new_page()
            page.add_init_script(PAGE_PROBE)
            page.goto(f"{platform.origin}/accounts/login/")
            page.fill("input[name=username]", "operator")
            page.fill("input[name=password]", "it-operator")
            page.click("button[type=submit]")
            page.wait_for_url(f"{platform.origin}/")
            page.goto(f"{platform.origin}/testbeds/{SLUG}/{'trace/' if on == 'trace' else ''}")
            page.wait_for_function("window.__live === true", timeout=30_000)
            cdp = page.context.new_cdp_session(page)
            cdp.send("Performance.enable")
            long_tasks(page)
            # The same page idle for as long as the flood lasts: what the machine alone costs it.
            page.wait_for_timeout(seconds * 1000)
            idle = long_tasks(page)

            outcome: dict = {}

            def emit_all():
                try:
                    values = {"slug": SLUG, "rate": rate, "total": total, "kind": KIND, "batch": batch}
                    out = platform.manage("shell", "-c", EMITTER % values)
                    outcome.update(json.loads(out.split("EMITTED", 1)[1]))
                except Exception as exc:  # reported, not raised in a thread
                    outcome["error"] = repr(exc)

            before = main_thread_ms(cdp)
            emitter = threading.Thread(target=emit_all)
            emitter.start()
            while emitter.is_alive():
                page.wait_for_timeout(200)  # keeps Playwright's loop turning while the flood runs
            if "error" in outcome:
                return {"error": outcome["error"]}
            emitted = outcome["ids"]
            # The last frames may still be on their way: wait for them, boundedly.
            deadline = time.monotonic() + 15
            while time.monotonic() < deadline and page.evaluate("window.__flood.size") < len(emitted):
                page.wait_for_timeout(100)
            page.wait_for_timeout(300)  # a frame or two for the last rows to go in
            after = main_thread_ms(cdp)
            received = set(page.evaluate("Array.from(window.__flood)"))
            tasks = long_tasks(page)
            trace_page = on == "trace"
            rows = page.evaluate("document.querySelectorAll('#trace-rows [role=row]').length") if trace_page else 0
            top = (
                page.evaluate("Number(document.querySelector('#trace-rows [role=row]').dataset.id)")
                if trace_page
                else 0
            )
            markup = page.evaluate("document.querySelectorAll('#trace-rows b').length") if trace_page else 0
            flush_ms = (
                page.evaluate("parseFloat(document.getElementById('trace').dataset.longestFlushMs || 0)")
                if trace_page
                else None
            )
            max_rows = int(page.evaluate("document.getElementById('trace').dataset.maxRows")) if trace_page else 0
            browser.close()
    finally:
        platform.stop()
    lost = sorted(set(emitted) - received)
    longest = max(tasks) if tasks else 0.0
    shown_ok = on != "trace" or (rows <= max_rows and top == emitted[-1] and markup == 0)
    return {
        "page": on,
        "rate_asked_per_s": rate,
        "events_per_emit": batch,
        "emitted": len(emitted),
        "emit_seconds": round(outcome["seconds"], 2),
        "rate_achieved_per_s": round(len(emitted) / outcome["seconds"], 1) if outcome["seconds"] else None,
        "received": len(received & set(emitted)),
        "lost": len(lost),
        "lost_ids_first": lost[:10],
        "rows_kept": rows,
        "rows_cap": max_rows,
        "newest_on_top": top == emitted[-1],
        "markup_rendered": markup,
        "long_tasks_over_50ms": None if tasks is None else len(tasks),
        "longest_task_ms": None if tasks is None else round(longest, 1),
        "longest_task_target_ms": LONG_TASK_TARGET_MS,
        "longest_insert_script_ms": flush_ms,
        "main_thread_ms_during_flood": {key: round(after[key] - before[key]) for key in after},
        "idle_long_tasks_over_50ms": None if idle is None else len(idle),
        "idle_longest_task_ms": None if not idle else round(max(idle), 1),
        "ok": not lost and shown_ok and longest <= LONG_TASK_TARGET_MS,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rate", type=int, default=200, help="events a second (default 200)")
    parser.add_argument("--seconds", type=float, default=5.0, help="how long the flood lasts (default 5 s)")
    parser.add_argument(
        "--batch", type=int, default=10, help="events per emit_many (one INSERT, one push; default 10; 1: emit each)"
    )
    parser.add_argument(
        "--page",
        choices=("trace", "overview"),
        default="trace",
        help="the page that watches (overview: the live link without the trace table, a baseline)",
    )
    args = parser.parse_args()
    exit_unless_services()
    print(json.dumps(run(args.rate, args.seconds, max(1, args.batch), args.page), indent=2))


if __name__ == "__main__":
    main()
