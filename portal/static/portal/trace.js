// The trace page, live: every "vlp:trace" event of the page's link (live.js) that matches the
// page's filters goes on top of the table. Built to keep up with hundreds of events a second:
// events wait in a queue and go into the page in one insert in an animation frame, at most every
// FLUSH_EVERY_MS (each insert lays the table out again), and the table keeps the newest MAX_ROWS rows. Event text goes in as text (textContent), never markup.
// Pause holds new events (and counts them) until Resume.
(function () {
  "use strict";
  const root = document.getElementById("trace");
  if (!root || root.dataset.live !== "true") return;
  const MAX_ROWS = parseInt(root.dataset.maxRows, 10) || 500;
  const FLUSH_EVERY_MS = 150; // a person reads no faster; the page stays responsive under a flood
  const level = root.dataset.level || "";
  const kind = root.dataset.kind || "";
  const body = document.getElementById("trace-rows");
  const table = body.closest(".trace-table");
  const linkState = document.getElementById("trace-link");
  const pauseButton = document.getElementById("trace-pause");
  const heldNote = document.getElementById("trace-held");
  const shown = new Set(Array.from(body.querySelectorAll("[data-id]"), (row) => row.dataset.id));
  let queue = []; // events waiting for the next frame, oldest first
  let held = []; // events that arrived while paused (the newest MAX_ROWS of them)
  let heldCount = 0;
  let paused = false;
  let frame = 0; // the pending flush (a timer, then an animation frame), 0 when none
  let lastFlush = 0;
  let noteFrame = 0;
  let received = 0;
  let rows = body.children.length; // rows in the table (live, first page and loaded older ones)

  function forget(events) {
    events.forEach((event) => shown.delete(String(event.id)));
  }

  function newest(events) {
    if (events.length <= MAX_ROWS) return events;
    forget(events.slice(0, events.length - MAX_ROWS));
    return events.slice(events.length - MAX_ROWS);
  }

  function matches(event) {
    return (!level || event.level === level) && (!kind || (typeof event.kind === "string" && event.kind.startsWith(kind)));
  }

  function pad(number, width) {
    return String(number).padStart(width || 2, "0");
  }

  function utc(iso) {
    const when = new Date(iso);
    if (isNaN(when)) return String(iso);
    return `${when.getUTCFullYear()}-${pad(when.getUTCMonth() + 1)}-${pad(when.getUTCDate())} ${pad(when.getUTCHours())}:${pad(when.getUTCMinutes())}:${pad(when.getUTCSeconds())}`;
  }

  function cell(row, child) {
    const span = document.createElement("span");
    span.setAttribute("role", "cell");
    if (typeof child === "string") span.textContent = child;
    else span.append(child);
    row.append(span);
    return span;
  }

  function element(tag, className, text) {
    const node = document.createElement(tag);
    if (className) node.className = className;
    node.textContent = text;
    return node;
  }

  function rowFor(event) {
    const row = document.createElement("div");
    const levelName = String(event.level);
    row.setAttribute("role", "row");
    row.dataset.id = String(event.id);
    row.dataset.level = levelName;
    row.dataset.kind = String(event.kind);
    row.className = `trace-row row-${levelName}`;
    const time = element("time", "", utc(event.time));
    time.setAttribute("datetime", String(event.time));
    cell(row, time);
    cell(row, element("span", `level level-${levelName}`, levelName));
    cell(row, element("code", "", String(event.kind)));
    cell(row, String(event.message)).className = "message";
    cell(row, event.actor ? String(event.actor) : element("span", "muted", "system"));
    return row;
  }

  function oldestRow() {
    const pages = table.querySelectorAll(".trace-page");
    for (let index = pages.length - 1; index >= 0; index -= 1) {
      if (pages[index].lastElementChild) return pages[index].lastElementChild;
    }
    return null;
  }

  // "Load older" asks for the events before the oldest row still shown.
  function pointOlderAt(row) {
    const older = document.getElementById("trace-older");
    const anchor = older && older.querySelector("a[hx-get]");
    if (!anchor || !row) return;
    const url = new URL(anchor.getAttribute("href"), location.href);
    url.searchParams.set("before", row.dataset.id);
    const fresh = anchor.cloneNode(true);
    fresh.setAttribute("href", url.search);
    fresh.setAttribute("hx-get", url.search);
    anchor.replaceWith(fresh);
    if (window.htmx) htmx.process(fresh);
  }

  function flush() {
    frame = 0;
    lastFlush = performance.now();
    if (!queue.length) return;
    const batch = newest(queue);
    queue = [];
    const fragment = document.createDocumentFragment();
    for (let index = batch.length - 1; index >= 0; index -= 1) fragment.append(rowFor(batch[index]));
    body.prepend(fragment);
    const empty = document.getElementById("trace-empty");
    if (empty) empty.remove();
    rows += batch.length;
    let trimmed = false;
    while (rows > MAX_ROWS) {
      const row = oldestRow();
      if (!row) break;
      shown.delete(row.dataset.id);
      row.remove();
      rows -= 1;
      trimmed = true;
    }
    if (trimmed) pointOlderAt(oldestRow());
    root.dataset.received = String(received);
    // What an insert costs the page (bench/portal_trace_bench.py reads it); layout comes after.
    const took = performance.now() - lastFlush;
    if (took > (parseFloat(root.dataset.longestFlushMs) || 0)) root.dataset.longestFlushMs = took.toFixed(1);
  }

  function schedule() {
    if (frame) return;
    const wait = lastFlush + FLUSH_EVERY_MS - performance.now();
    if (wait <= 0) {
      frame = requestAnimationFrame(flush);
      return;
    }
    frame = setTimeout(() => {
      frame = requestAnimationFrame(flush);
    }, wait);
  }

  function showHeld() {
    heldNote.textContent = heldCount ? `${heldCount} new event(s) held while paused` : "";
    pauseButton.textContent = paused ? `Resume${heldCount ? ` (${heldCount} new)` : ""}` : "Pause";
  }

  document.addEventListener("vlp:trace", (message) => {
    const event = message.detail;
    if (!event || event.id === undefined || !matches(event)) return;
    const id = String(event.id);
    if (shown.has(id)) return; // the socket's backlog repeats what the page already shows
    shown.add(id);
    received += 1;
    if (paused) {
      held.push(event);
      heldCount += 1;
      if (held.length > MAX_ROWS * 2) held = newest(held);
      if (!noteFrame) {
        noteFrame = requestAnimationFrame(() => {
          noteFrame = 0;
          showHeld();
        });
      }
      return;
    }
    queue.push(event);
    schedule();
  });

  document.addEventListener("vlp:live", (message) => {
    const connected = message.detail && message.detail.connected;
    linkState.dataset.state = connected ? "live" : "down";
    linkState.textContent = connected ? "● live" : "▲ live link lost — reconnecting";
  });

  // Rows that "load older" brought: counted, and known, so the socket's backlog does not repeat them.
  document.body.addEventListener("htmx:afterSettle", () => {
    rows = 0;
    table.querySelectorAll(".trace-page > [data-id]").forEach((row) => {
      shown.add(row.dataset.id);
      rows += 1;
    });
  });

  pauseButton.hidden = false;
  pauseButton.addEventListener("click", () => {
    paused = !paused;
    pauseButton.setAttribute("aria-pressed", String(paused));
    if (!paused) {
      queue = queue.concat(newest(held));
      held = [];
      heldCount = 0;
      schedule();
    }
    showHeld();
  });
  linkState.dataset.state = "down";
  linkState.textContent = "○ connecting…";
})();
