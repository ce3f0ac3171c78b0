// The configuration page's script: order the nodes by drag and drop or by keyboard (the
// position numbers stay the form's truth, so the POST is the same as without a script),
// ask for a new preview after a reorder, and move the delivery rows live on the
// "vlp:trace" events of live.js (with a refresh of the rows fragment to catch up).
(function () {
  "use strict";
  const REFRESH_THROTTLE_MS = 1000; // at most one rows-fragment refresh a second
  const form = document.getElementById("configure-form");
  const list = document.getElementById("node-order");
  const status = document.getElementById("order-status");

  // --- ordering

  function entries() {
    return Array.from(list.querySelectorAll(":scope > .node-entry"));
  }

  function renumber(moved) {
    entries().forEach((entry, index) => {
      entry.querySelector(".position-input").value = index + 1;
    });
    if (moved) {
      const position = entries().indexOf(moved) + 1;
      status.textContent = `${moved.dataset.name} is now at position ${position} of ${entries().length}.`;
    }
    form.dispatchEvent(new CustomEvent("reordered", { bubbles: true }));
  }

  function setUpOrdering() {
    if (!form || !list) return;
    document.querySelectorAll(".with-script").forEach((element) => (element.hidden = false));
    let dragged = null;
    entries().forEach((entry) => {
      const handle = entry.querySelector(".handle");
      handle.hidden = false;
      entry.draggable = true;
      entry.addEventListener("dragstart", (event) => {
        dragged = entry;
        entry.classList.add("dragging");
        event.dataTransfer.effectAllowed = "move";
        event.dataTransfer.setData("text/plain", entry.dataset.node);
      });
      entry.addEventListener("dragend", () => {
        entry.classList.remove("dragging");
        dragged = null;
      });
      entry.addEventListener("dragover", (event) => {
        if (dragged) event.preventDefault(); // allows the drop
      });
      entry.addEventListener("drop", (event) => {
        event.preventDefault();
        if (!dragged || dragged === entry) return;
        // The dragged node takes the target's place: after it going down, before it going up.
        const all = entries();
        if (all.indexOf(dragged) < all.indexOf(entry)) entry.after(dragged);
        else entry.before(dragged);
        renumber(dragged);
      });
      handle.addEventListener("keydown", (event) => {
        let moved = false;
        if (event.key === "ArrowUp" && entry.previousElementSibling) {
          entry.previousElementSibling.before(entry);
          moved = true;
        } else if (event.key === "ArrowDown" && entry.nextElementSibling) {
          entry.nextElementSibling.after(entry);
          moved = true;
        } else if (event.key === "Home" && entry !== list.firstElementChild) {
          list.prepend(entry);
          moved = true;
        } else if (event.key === "End" && entry !== list.lastElementChild) {
          list.append(entry);
          moved = true;
        }
        if (!moved) return;
        event.preventDefault();
        handle.focus(); // moving the row in the DOM took the focus away
        renumber(entry);
      });
    });
    // A typed position moves the row there (before a row of the same number), then all are renumbered.
    list.addEventListener("change", (event) => {
      if (!event.target.classList.contains("position-input")) return;
      const changed = event.target.closest(".node-entry");
      const wanted = (entry) => {
        const value = parseInt(entry.querySelector(".position-input").value, 10);
        return Number.isNaN(value) ? Infinity : value;
      };
      const sorted = entries()
        .map((entry, index) => ({ entry, index }))
        .sort((a, b) => wanted(a.entry) - wanted(b.entry) || (a.entry === changed ? -1 : b.entry === changed ? 1 : a.index - b.index));
      sorted.forEach(({ entry }) => list.append(entry));
      renumber(changed);
    });
  }

  // --- live rows

  let refreshTimer = null;
  let lastRefresh = 0;

  function refreshRows() {
    if (refreshTimer || !window.htmx) return;
    const wait = Math.max(0, lastRefresh + REFRESH_THROTTLE_MS - Date.now());
    refreshTimer = setTimeout(() => {
      refreshTimer = null;
      lastRefresh = Date.now();
      const rows = document.getElementById("configurations");
      if (rows) window.htmx.trigger(rows, "refresh");
    }, wait);
  }

  function setRow(id, state, detail) {
    const row = document.querySelector(`#configurations tr[data-row="${id}"]`);
    if (!row || !state) return false;
    row.dataset.state = state;
    const label = row.querySelector("[data-state-label]");
    label.textContent = state;
    label.className = `state state-${state}`;
    if (detail) row.querySelector("[data-detail]").textContent = detail;
    return true;
  }

  function detailOf(data) {
    if (data.state === "failed" && data.reason) return data.reason;
    if (data.state === "applied" && data.achieved_frequency_hz != null) {
      return `generates ${Number(data.achieved_frequency_hz.toFixed(3))} Hz`;
    }
    return "";
  }

  function recount(article) {
    const states = Array.from(article.querySelectorAll("tr[data-row]")).map((row) => row.dataset.state);
    const count = (name) => states.filter((state) => state === name).length;
    const onTheWay = states.length - count("applied") - count("failed");
    article.querySelector("[data-progress]").textContent =
      `${count("applied")} applied · ${count("failed")} failed · ${onTheWay} on the way`;
  }

  function shown(configuration) {
    return Boolean(document.getElementById(`configuration-${configuration}`));
  }

  document.addEventListener("vlp:trace", (event) => {
    const trace = event.detail || {};
    const kind = trace.kind || "";
    const data = trace.data || {};
    if (!kind.startsWith("delivery.") && !kind.startsWith("configuration.")) return;
    let touched = false;
    if (data.node_configuration) touched = setRow(data.node_configuration, data.state, detailOf(data));
    if (Array.isArray(data.node_configurations) && data.state) {
      data.node_configurations.forEach((id) => {
        touched = setRow(typeof id === "object" ? id.id : id, data.state, detailOf(data)) || touched;
      });
    }
    document.querySelectorAll("#configurations article.configuration").forEach(recount);
    // A configuration not on the page yet (made elsewhere), or a change the row alone does not
    // show (achieved frequency, a new slot, the Cancel button): fetch the fragment.
    if (touched || (data.configuration && !shown(data.configuration)) || kind === "delivery.rescheduled") refreshRows();
  });

  document.addEventListener("vlp:live", (event) => {
    document.body.dataset.live = event.detail && event.detail.connected ? "connected" : "disconnected";
    if (event.detail && event.detail.connected) refreshRows(); // catch up on what the link missed
  });

  setUpOrdering();
})();
