// The MQTT test console's page: talks to the console socket (/ws/testbeds/<slug>/mqtt/,
// nodes/sockets/mqtt_console.py), which holds every rule. The socket answers each request
// in order (subscribed / unsubscribed / published / error), so the page keeps its requests
// in a queue and puts each answer — an error above all — beside the field it was about.
// Everything from the broker is shown as text (textContent), never as markup.
(function () {
  "use strict";
  const root = document.getElementById("mqtt-console");
  const slug = document.body.dataset.testbed;
  if (!root || !slug) return;
  const enabled = root.dataset.enabled === "true";
  const keep = parseInt(root.dataset.messagesShown, 10) || 200;
  const RETRY_MIN_MS = 500;
  const RETRY_MAX_MS = 10000;
  const $ = (id) => document.getElementById(id);
  const link = $("mqtt-link");
  const subscribeForm = $("subscribe-form");
  const publishForm = $("publish-form");
  const subscriptions = $("subscriptions");
  const messages = $("messages");
  const pending = []; // what each coming answer is about: {action, filter?}
  let socket = null;
  let retry = RETRY_MIN_MS;
  let dropped = 0;

  function setLink(state, text) {
    link.dataset.state = state;
    link.textContent = text;
  }

  function setError(id, text) {
    const box = $(id);
    if (!box) return;
    box.textContent = text || "";
    const field = document.querySelector(`[aria-describedby~="${id}"]`);
    if (field) field.setAttribute("aria-invalid", text ? "true" : "false");
  }

  function clearPublishErrors() {
    ["publish-topic-error", "publish-payload-error", "publish-qos-error", "publish-error"].forEach((id) => setError(id, ""));
    $("publish-done").textContent = "";
  }

  // The socket's error names no field; its words do (topics.TopicError and the consumer's checks).
  function publishErrorField(message) {
    const text = message.toLowerCase();
    if (text.includes("mqtt broker")) return "publish-error";
    if (text.includes("payload") || text.includes("base64")) return "publish-payload-error";
    if (text.includes("qos") || text.includes("retain")) return "publish-qos-error";
    return "publish-topic-error";
  }

  function send(frame, about) {
    if (!socket || socket.readyState !== WebSocket.OPEN) return false;
    pending.push(about);
    socket.send(JSON.stringify(frame));
    return true;
  }

  function renderSubscription(filter) {
    const none = subscriptions.querySelector(".none");
    if (none) none.remove();
    if (subscriptions.querySelector(`li[data-filter="${CSS.escape(filter)}"]`)) return;
    const item = document.createElement("li");
    item.dataset.filter = filter;
    const code = document.createElement("code");
    code.textContent = filter;
    const button = document.createElement("button");
    button.type = "button";
    button.className = "secondary";
    button.textContent = "Unsubscribe";
    button.setAttribute("aria-label", `Unsubscribe from ${filter}`);
    button.addEventListener("click", () => send({ type: "unsubscribe", filter }, { action: "unsubscribe", filter }));
    item.append(code, button);
    subscriptions.append(item);
  }

  function forgetSubscription(filter) {
    const item = subscriptions.querySelector(`li[data-filter="${CSS.escape(filter)}"]`);
    if (item) item.remove();
    if (!subscriptions.children.length) {
      const none = document.createElement("li");
      none.className = "muted none";
      none.textContent = "nothing yet";
      subscriptions.append(none);
    }
  }

  function renderMessage(frame) {
    const row = document.createElement("tr");
    const when = new Date(frame.received_at);
    const cells = [
      isNaN(when) ? String(frame.received_at) : when.toLocaleTimeString([], { hour12: false }),
      frame.topic,
      `${frame.qos}${frame.retain ? " retained" : ""}`,
      frame.encoding === "base64" ? `(base64) ${frame.payload}` : frame.payload,
    ];
    cells.forEach((text, index) => {
      const cell = document.createElement("td");
      if (index === 1) cell.className = "topic";
      cell.textContent = text;
      row.append(cell);
    });
    messages.prepend(row);
    while (messages.children.length > keep) messages.lastElementChild.remove();
  }

  function answer(frame) {
    const about = pending.shift() || { action: "none" };
    if (frame.type === "error") {
      if (about.action === "subscribe" || about.action === "unsubscribe") setError("subscribe-filter-error", frame.message);
      else if (about.action === "publish") setError(publishErrorField(frame.message), frame.message);
      else setLink("error", frame.message);
      return;
    }
    if (frame.type === "subscribed") {
      setError("subscribe-filter-error", "");
      renderSubscription(frame.filter);
    } else if (frame.type === "unsubscribed") {
      forgetSubscription(frame.filter);
    } else if (frame.type === "published") {
      clearPublishErrors();
      $("publish-done").textContent = `Published to ${frame.topic} (QoS ${frame.qos}) at ${new Date().toLocaleTimeString([], { hour12: false })}.`;
    }
  }

  function connect() {
    const scheme = location.protocol === "https:" ? "wss" : "ws";
    socket = new WebSocket(`${scheme}://${location.host}/ws/testbeds/${encodeURIComponent(slug)}/mqtt/`);
    setLink("connecting", "connecting…");
    socket.addEventListener("message", (message) => {
      let frame;
      try {
        frame = JSON.parse(message.data);
      } catch (error) {
        return;
      }
      if (frame.type === "ready") {
        retry = RETRY_MIN_MS;
        pending.length = 0;
        setLink("ready", `ready — broker ${frame.state}`);
        // A socket opened again subscribes again to what the page shows.
        subscriptions.querySelectorAll("li[data-filter]").forEach((item) => {
          send({ type: "subscribe", filter: item.dataset.filter }, { action: "subscribe", filter: item.dataset.filter });
        });
      } else if (frame.type === "message") {
        renderMessage(frame);
      } else if (frame.type === "dropped") {
        dropped += frame.count;
        $("messages-dropped").textContent = `${dropped} message(s) arrived faster than the page could take them and were dropped.`;
      } else {
        answer(frame);
      }
    });
    socket.addEventListener("close", (closed) => {
      pending.length = 0;
      if (closed.code === 4403) {
        setLink("closed", "closed: only operators and managers of this testbed may use the console");
        return;
      }
      setLink("closed", `disconnected — trying again in ${Math.round(retry / 1000)} s`);
      setTimeout(connect, retry);
      retry = Math.min(retry * 2, RETRY_MAX_MS);
    });
  }

  subscribeForm.addEventListener("submit", (event) => {
    event.preventDefault();
    const filter = $("subscribe-filter").value;
    setError("subscribe-filter-error", "");
    if (!send({ type: "subscribe", filter }, { action: "subscribe", filter })) {
      setError("subscribe-filter-error", "The console is not connected; try again in a moment.");
    }
  });

  publishForm.addEventListener("submit", (event) => {
    event.preventDefault();
    clearPublishErrors();
    const frame = {
      type: "publish",
      topic: $("publish-topic").value,
      payload: $("publish-payload").value,
      encoding: $("publish-encoding").value,
      qos: parseInt($("publish-qos").value, 10),
      retain: $("publish-retain").checked,
    };
    if (!send(frame, { action: "publish" })) setError("publish-error", "The console is not connected; try again in a moment.");
  });

  $("messages-clear").addEventListener("click", () => {
    messages.replaceChildren();
    dropped = 0;
    $("messages-dropped").textContent = "";
  });

  if (enabled && window.WebSocket) connect();
})();
