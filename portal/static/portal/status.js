// The status indicators (portal/_status.html): htmx polls them; this keeps a disclosure the
// user opened open across refreshes, skips a refresh that changes nothing (no flicker, no
// repeated announcement), asks at once when the trace reports a broker change, and says so
// when the server itself does not answer.
(function () {
  "use strict";
  const box = document.getElementById("vlp-status");
  if (!box) return;
  let last = box.innerHTML;

  function openKeys() {
    return new Set(Array.from(box.querySelectorAll("details[open]"), (item) => item.dataset.light));
  }

  document.addEventListener("vlp:trace", (event) => {
    const kind = event.detail && event.detail.kind;
    if (typeof kind === "string" && kind.startsWith("broker.") && window.htmx) htmx.trigger(box, "vlp-refresh");
  });

  box.addEventListener("htmx:beforeSwap", (event) => {
    if (event.detail.target !== box) return;
    if (!event.detail.xhr || event.detail.xhr.status !== 200) {
      event.detail.shouldSwap = false;
      return;
    }
    box.classList.remove("status-stale");
    const text = event.detail.serverResponse;
    if (text === last) {
      event.detail.shouldSwap = false;
      return;
    }
    last = text;
    box.dataset.keepOpen = Array.from(openKeys()).join(" ");
  });

  box.addEventListener("htmx:afterSwap", (event) => {
    if (event.detail.target !== box) return;
    const keep = new Set((box.dataset.keepOpen || "").split(" ").filter(Boolean));
    box.querySelectorAll("details").forEach((item) => {
      if (keep.has(item.dataset.light)) item.open = true;
    });
  });

  // The web server did not answer: the lights are as of the last answer, and the page says so.
  function stale() {
    box.classList.add("status-stale");
    box.title = "The server did not answer; these lights are as of its last answer.";
  }
  box.addEventListener("htmx:sendError", stale);
  box.addEventListener("htmx:responseError", stale);
  box.addEventListener("htmx:afterRequest", (event) => {
    if (event.detail.successful) box.removeAttribute("title");
  });
})();
