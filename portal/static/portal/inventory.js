// Live updates of the overview's plan, the node list, a node's page and the members page, from
// the page's trace link (live.js re-sends every trace event as a "vlp:trace" DOM event).
//
// The server stays the source of truth: an event that names nodes shown here marks them, and
// their states are asked for in one batched request (``data-states-url``) a moment later; an
// alive reading is applied at once (only if newer than what is shown); a change of the set of
// nodes or members re-reads the region that lists them (``data-refresh-url``, an htmx fragment).
(function () {
  "use strict";
  const root = document.querySelector(".inventory");
  if (!root) return;
  const BATCH_MS = 300; // wait this long for more events before asking for states
  const REGION_MS = 600; // and this long before re-reading a region
  const statesUrl = root.dataset.statesUrl;
  const perRequest = Number(root.dataset.statesPerRequest || 200);
  const batteryLowMv = Number(root.dataset.batteryLowMv || 0);
  const trailPoses = Number(root.dataset.trailPoses || 20);
  let lastCapture = Number(root.dataset.lastCapture || 0);
  const dirty = new Set();
  const dirtyRegions = new Set();
  let timer = null;
  let regionTimer = null;

  const NODE_SET_KINDS = new Set(["node.added", "node.created", "node.updated", "node.retired", "node.purged"]);
  const MEMBER_KINDS = new Set(["member.changed", "member.removed"]);

  function shown(eui) {
    return document.querySelectorAll(`[data-dev-eui="${CSS.escape(eui)}"]`);
  }

  function euisOf(data) {
    const found = [];
    if (typeof data.dev_eui === "string") found.push(data.dev_eui);
    if (Array.isArray(data.nodes)) data.nodes.forEach((n) => typeof n === "string" && found.push(n));
    if (Array.isArray(data.node_configurations)) {
      data.node_configurations.forEach((row) => row && typeof row.dev_eui === "string" && found.push(row.dev_eui));
    }
    return found;
  }

  function setFields(element, values) {
    for (const [field, text] of Object.entries(values)) {
      element.querySelectorAll(`[data-field="${field}"]`).forEach((target) => {
        target.textContent = text === "" && field === "pending" ? "—" : text;
      });
    }
  }

  function apply(eui, state) {
    shown(eui).forEach((element) => {
      element.setAttribute("class", `${element.dataset.baseClass || ""} ${state.classes}`.trim());
      if (element.hasAttribute("aria-label")) element.setAttribute("aria-label", state.summary);
      element.dataset.lastSeen = state.last_seen;
      setFields(element, {
        summary: state.summary,
        current: state.current,
        pending: state.pending,
        seen: state.seen,
        battery: state.battery,
        temperature: state.temperature,
      });
    });
  }

  async function askStates() {
    timer = null;
    const euis = [...dirty];
    dirty.clear();
    for (let i = 0; i < euis.length; i += perRequest) {
      const query = new URLSearchParams();
      euis.slice(i, i + perRequest).forEach((eui) => query.append("dev_eui", eui));
      try {
        const answer = await fetch(`${statesUrl}?${query}`, { credentials: "same-origin", headers: { Accept: "application/json" } });
        if (!answer.ok) continue;
        const body = await answer.json();
        for (const [eui, state] of Object.entries(body.states)) apply(eui, state);
      } catch (error) {
        euis.slice(i, i + perRequest).forEach((eui) => dirty.add(eui)); // asked again with the next event
      }
    }
  }

  function mark(euis) {
    euis.forEach((eui) => shown(eui).length && dirty.add(eui));
    if (dirty.size && !timer && statesUrl) timer = setTimeout(askStates, BATCH_MS);
  }

  function alive(data) {
    const at = Date.parse(data.last_seen_at);
    shown(data.dev_eui).forEach((element) => {
      const before = element.dataset.lastSeen ? Date.parse(element.dataset.lastSeen) : -Infinity;
      if (!(at > before)) return; // the backlog replays older readings than the page shows
      element.dataset.lastSeen = data.last_seen_at;
      const low = data.battery_mv < batteryLowMv;
      element.classList.remove("seen-never", "seen-silent");
      element.classList.add("seen-recent");
      element.classList.toggle("battery-low", low);
      setFields(element, {
        seen: "seen just now",
        battery: `battery ${data.battery_mv} mV${low ? " (low)" : ""}`,
        temperature: `${Number(data.temperature_c).toFixed(1)} °C`,
      });
    });
    mark([data.dev_eui]); // the summary's words come from the server
  }

  function refreshRegions(topic) {
    document.querySelectorAll("[data-refresh-on]").forEach((region) => {
      if (region.dataset.refreshOn.split(" ").includes(topic)) dirtyRegions.add(region.id);
    });
    if (dirtyRegions.size && !regionTimer) regionTimer = setTimeout(rereadRegions, REGION_MS);
  }

  function rereadRegions() {
    regionTimer = null;
    const ids = [...dirtyRegions];
    dirtyRegions.clear();
    ids.forEach((id) => {
      const region = document.getElementById(id);
      if (!region) return;
      if (region.contains(document.activeElement) && document.activeElement.matches("input, select, textarea")) {
        return; // someone is typing there: leave it be
      }
      if (window.htmx) {
        window.htmx.ajax("GET", region.dataset.refreshUrl, { target: region, swap: "outerHTML" });
      }
    });
  }

  // --- the robot on the plan
  const SVG = "http://www.w3.org/2000/svg";
  function robot(data) {
    const pose = data.pose;
    const map = document.querySelector(".room-map");
    if (!map || !pose || !(Number(data.capture) > lastCapture)) return;
    lastCapture = Number(data.capture);
    const x0 = Number(map.dataset.x0);
    const y1 = Number(map.dataset.y1);
    const r = Number(map.dataset.radius) * 2;
    const group = map.querySelector(".robot");
    const cx = pose.x - x0;
    const cy = y1 - pose.y;
    const trail = group.querySelector(".trail");
    const points = (trail.getAttribute("points") || "").split(" ").filter(Boolean);
    points.push(`${cx.toFixed(3)},${cy.toFixed(3)}`);
    trail.setAttribute("points", points.slice(-trailPoses).join(" "));
    const corner = (length, turn) =>
      `${(cx + length * Math.cos(-pose.yaw + turn)).toFixed(3)} ${(cy + length * Math.sin(-pose.yaw + turn)).toFixed(3)}`;
    let arrow = group.querySelector(".pose");
    if (!arrow) {
      arrow = document.createElementNS(SVG, "path");
      arrow.setAttribute("class", "pose");
      group.appendChild(arrow);
    }
    arrow.setAttribute("d", `M${corner(1.6 * r, 0)}L${corner(r, 2.5)}L${corner(r, -2.5)}Z`);
    group.removeAttribute("hidden");
    const heading = Math.round((pose.yaw * 180) / Math.PI);
    const words = `Robot at x=${pose.x.toFixed(2)} m, y=${pose.y.toFixed(2)} m, heading ${heading}°`;
    setFields(group, { robot: words });
  }

  document.addEventListener("vlp:trace", (event) => {
    const trace = event.detail || {};
    const kind = trace.kind || "";
    const data = trace.data || {};
    if (kind === "node.alive") return alive(data);
    if (kind === "capture.done") return robot(data);
    if (NODE_SET_KINDS.has(kind)) refreshRegions("nodes");
    if (MEMBER_KINDS.has(kind)) return refreshRegions("members");
    if (kind.startsWith("delivery.") || kind.startsWith("configuration.") || kind.startsWith("node.")) {
      const euis = euisOf(data);
      mark(euis);
      euis.forEach((eui) => refreshRegions(`node:${eui}`));
      // An event about rows without their nodes (a rescheduling, a cancel): re-read every node shown.
      if (!euis.length && (kind.startsWith("delivery.") || kind === "configuration.cancelled")) {
        mark([...document.querySelectorAll("[data-dev-eui]")].map((element) => element.dataset.devEui));
      }
    }
  });

  document.addEventListener("vlp:live", (event) => {
    document.querySelectorAll("[data-live-state]").forEach((element) => {
      element.hidden = false;
      element.textContent = event.detail.connected ? "Live updates: on." : "Live updates: reconnecting…";
    });
  });
})();
