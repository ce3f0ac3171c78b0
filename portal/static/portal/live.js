// The page's live link: one trace socket for the testbed the page is about
// (<body data-testbed>), each trace event re-sent as a "vlp:trace" DOM event, and the
// link's state as "vlp:live" ({connected}). Pages listen; none opens its own trace socket.
(function () {
  "use strict";
  const slug = document.body.dataset.testbed;
  if (!slug || !window.WebSocket) return;
  const RETRY_MIN_MS = 500;
  const RETRY_MAX_MS = 10000;
  let retry = RETRY_MIN_MS;

  function announce(name, detail) {
    document.dispatchEvent(new CustomEvent(name, { detail }));
  }

  function connect() {
    const scheme = location.protocol === "https:" ? "wss" : "ws";
    const socket = new WebSocket(`${scheme}://${location.host}/ws/testbeds/${encodeURIComponent(slug)}/trace/`);
    socket.addEventListener("open", () => {
      retry = RETRY_MIN_MS;
      announce("vlp:live", { connected: true });
    });
    socket.addEventListener("message", (message) => {
      let frame;
      try {
        frame = JSON.parse(message.data);
      } catch (error) {
        return;
      }
      if (frame.type === "event") announce("vlp:trace", frame.event);
    });
    socket.addEventListener("close", (closed) => {
      announce("vlp:live", { connected: false, code: closed.code });
      if (closed.code === 4403 || closed.code === 4404) return; // no longer a member: do not knock again
      setTimeout(connect, retry);
      retry = Math.min(retry * 2, RETRY_MAX_MS);
    });
  }
  connect();
})();
