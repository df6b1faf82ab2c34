// Time on the page, for the study's record of each page (the server's page_visits): how long
// this page load was active (visible and focused) and how long it was hidden or in the
// background. Sent as `page_time` events, each with only the time since the previous report
// (the server adds them up), so several reports per page load are fine:
//
//   {"kind": "page_time", "page": <page kind>,
//    "detail": {"step": <progress.page>, "active_ms", "hidden_ms", "shown": 1 | 0}}
//
// `shown` is 1 on the first report of a page load (the server counts loads with it). A report
// goes out when the page is hidden (another tab, a minimised window, a locked phone), when
// it is left (pagehide, and the Navigation API's navigate event where the browser has one),
// and when a page's script calls reportPageTime() just before it moves on to the next step.
// Requests use keepalive, so they survive the page unloading; failures are ignored.

import { logEvent } from "/static/js/net.js";

const MAX_MS = 86_400_000; // the server takes at most a day per report

let clock = null;

const isActive = () => document.visibilityState === "visible" && document.hasFocus();

/** Book the time since the last change to the state it was spent in, then look again. */
function settle() {
  const now = performance.now();
  const elapsed = Math.max(0, now - clock.since);
  if (clock.active) clock.activeMs += elapsed;
  else clock.hiddenMs += elapsed;
  clock.since = now;
  clock.active = isActive();
}

/** Send the time since the previous report (nothing when there is none to send). */
export function reportPageTime() {
  if (!clock) return;
  settle();
  const active = Math.min(MAX_MS, Math.round(clock.activeMs));
  const hidden = Math.min(MAX_MS, Math.round(clock.hiddenMs));
  if (!clock.first && active + hidden === 0) return;
  // what was not sent (a fraction of a millisecond) waits for the next report
  clock.activeMs = Math.max(0, clock.activeMs - active);
  clock.hiddenMs = Math.max(0, clock.hiddenMs - hidden);
  logEvent("page_time", { step: clock.step, active_ms: active, hidden_ms: hidden,
    shown: clock.first ? 1 : 0 });
  clock.first = false;
}

/** Start measuring this page load (once; pages without #page-data are not measured). */
export function startPageTime(data) {
  if (clock || !data || !data.progress) return;
  clock = { step: data.progress.page, since: performance.now(), active: isActive(),
    activeMs: 0, hiddenMs: 0, first: true };
  window.addEventListener("focus", settle);
  window.addEventListener("blur", settle);
  document.addEventListener("visibilitychange", () => {
    if (document.visibilityState === "hidden") reportPageTime();
    else settle();
  });
  window.addEventListener("pagehide", reportPageTime);
  // a page restored from the back/forward cache is a new showing of it (history.js then
  // reloads it, which starts a new count anyway)
  window.addEventListener("pageshow", (event) => {
    if (!event.persisted) return;
    clock.since = performance.now();
    clock.active = isActive();
    clock.activeMs = clock.hiddenMs = 0;
    clock.first = true;
  });
  // before the browser leaves for another document (a link, a step's location.assign)
  if (window.navigation && typeof window.navigation.addEventListener === "function") {
    window.navigation.addEventListener("navigate", (event) => {
      if (!event.hashChange && !(event.destination && event.destination.sameDocument)) reportPageTime();
    });
  }
}
