// The Detection page's live parts (the page works without them: every control is a plain form).
// - New captures: a "capture.*" trace event (live.js re-sends it as "vlp:trace") makes htmx
//   reload the latest capture and the gallery; while the live link is down and a capture is
//   pending or periodic fetching is on, the latest panel asks every few seconds instead.
// - Driving: the drive form is sent without reloading the page, by its buttons and, while the
//   drive panel has the focus, by the arrow keys (Q/E rotate, space stops, +/- change the speed).
(function () {
  "use strict";
  const DEBOUNCE_MS = 250; // the backlog sent on connect arrives as a burst of events
  const SPEED_STEP = 0.05;
  const KEYS = {
    ArrowUp: "forward",
    ArrowDown: "backward",
    ArrowLeft: "left",
    ArrowRight: "right",
    q: "rotate_left",
    e: "rotate_right",
    " ": "stop",
  };
  let connected = false;
  const timers = {};

  function later(name, action) {
    clearTimeout(timers[name]);
    timers[name] = setTimeout(action, DEBOUNCE_MS);
  }

  function tell(name) {
    if (window.htmx) window.htmx.trigger(document.body, name);
  }

  window.vlpDetection = {
    get connected() {
      return connected;
    },
    shouldPoll() {
      if (connected) return false;
      const latest = document.getElementById("panel-latest");
      const fetch = document.getElementById("panel-fetch");
      return Boolean(
        (latest && latest.dataset.pending === "true") || (fetch && fetch.dataset.periodic === "on"),
      );
    },
  };

  document.addEventListener("vlp:live", (event) => {
    connected = Boolean(event.detail && event.detail.connected);
  });
  document.addEventListener("vlp:trace", (event) => {
    const kind = (event.detail && event.detail.kind) || "";
    if (kind.startsWith("capture.")) later("captures", () => tell("vlp-captures"));
    if (kind.startsWith("robot.periodic_")) later("periodic", () => tell("vlp-periodic"));
  });

  // --- driving

  function speedInput(form) {
    return form.querySelector("input[name=speed]");
  }

  function showSpeed(form) {
    const input = speedInput(form);
    const output = form.querySelector("output[for=drive-speed]");
    if (input && output) output.textContent = `${Math.round(Number(input.value) * 100)} % of full speed`;
  }

  async function drive(form, direction) {
    const fieldset = form.querySelector("fieldset");
    if (fieldset && fieldset.disabled) return;
    const result = form.querySelector("#drive-result");
    const body = new FormData(form);
    body.set("direction", direction);
    form.dataset.driving = direction;
    try {
      // Not form.action: the form has an input named "action", which that property would be.
      const answer = await fetch(form.getAttribute("action"), {
        method: "POST",
        body,
        headers: { "HX-Request": "true" },
        credentials: "same-origin",
      });
      const text = await answer.text();
      if (result) {
        if (answer.ok) result.innerHTML = text;
        else result.textContent = `The page answered ${answer.status}: ${answer.statusText}`;
      }
    } catch (error) {
      if (result) result.textContent = "The server could not be reached.";
    } finally {
      delete form.dataset.driving;
    }
  }

  function setUp(form) {
    if (form.dataset.ready) return;
    form.dataset.ready = "1";
    showSpeed(form);
    const input = speedInput(form);
    if (input) input.addEventListener("input", () => showSpeed(form));
    form.addEventListener("submit", (event) => {
      event.preventDefault();
      const button = event.submitter;
      drive(form, button && button.value ? button.value : "stop");
    });
    form.addEventListener("keydown", (event) => {
      if (event.altKey || event.ctrlKey || event.metaKey) return;
      const target = event.target;
      // Typing in the duration field, or moving the slider, keeps its own keys.
      if (target && target.matches && target.matches("input[type=number], input[type=range]")) return;
      const key = event.key.length === 1 ? event.key.toLowerCase() : event.key;
      // Space or Enter on a focused button presses that button (its own direction).
      if (target && target.tagName === "BUTTON" && (key === " " || key === "Enter")) return;
      if (key === "+" || key === "-") {
        if (input) {
          const value = Math.min(1, Math.max(0, Number(input.value) + (key === "+" ? SPEED_STEP : -SPEED_STEP)));
          input.value = value.toFixed(2);
          showSpeed(form);
        }
        event.preventDefault();
        return;
      }
      const direction = KEYS[key];
      if (!direction) return;
      event.preventDefault();
      if (!event.repeat || !form.dataset.driving) drive(form, direction);
    });
  }

  function ready() {
    document.querySelectorAll("form[data-drive]").forEach(setUp);
  }
  if (document.readyState === "loading") document.addEventListener("DOMContentLoaded", ready);
  else ready();
})();
