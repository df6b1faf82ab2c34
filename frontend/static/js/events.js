// Page events for the study log: the page was shown (or reloaded, or restored from the
// browser's back/forward cache), and the participant left the page or came back (another tab
// or window, a minimised browser). Only participant pages (those with #page-data) log.
// Leaving the page by navigating (the next step, a reload) is not "focus lost": the browser
// hides a page it unloads, so everything after `pagehide` is ignored. The time spent on each
// page is measured and reported by page-time.js.

import { logEvent, pageData } from "/static/js/net.js";
import { startPageTime } from "/static/js/page-time.js";

const data = pageData();

if (data && !window.__studyEventsInstalled) {
  window.__studyEventsInstalled = true;
  startPageTime(data); // the page's active and hidden time (page-time.js)
  const step = data.progress ? data.progress.page : null;
  const base = () => ({ step, visibility: document.visibilityState });
  let leaving = false;

  // After the load event, so the log never competes with the page's own files.
  const shown = () => setTimeout(() => {
    const navigation = performance.getEntriesByType("navigation")[0];
    logEvent("page_shown", {
      ...base(),
      navigation: navigation ? navigation.type : "unknown",
      viewport: `${window.innerWidth}x${window.innerHeight}`,
    });
    if (navigation && navigation.type === "reload") logEvent("reload", base());
  }, 0);
  if (document.readyState === "complete") shown();
  else window.addEventListener("load", shown, { once: true });

  // One "lost" per absence: blur and visibilitychange often fire together.
  let away = !document.hasFocus() || document.visibilityState === "hidden";
  let awaySince = away ? Date.now() : 0;

  const lost = (reason) => {
    if (away || leaving) return;
    away = true;
    awaySince = Date.now();
    logEvent("focus_lost", { ...base(), reason });
  };
  const gained = (reason) => {
    if (!away || leaving) return;
    away = false;
    logEvent("focus_gained", { ...base(), reason, away_ms: awaySince ? Date.now() - awaySince : null });
    awaySince = 0;
  };

  window.addEventListener("blur", () => lost("blur"));
  window.addEventListener("focus", () => gained("focus"));
  document.addEventListener("visibilitychange", () => {
    if (document.visibilityState === "hidden") lost("hidden");
    else if (document.hasFocus()) gained("visible");
  });
  window.addEventListener("pagehide", () => { leaving = true; });
  window.addEventListener("pageshow", (event) => {
    if (!event.persisted) return;
    leaving = false;
    logEvent("resumed", { ...base(), reason: "back_forward_cache" });
  });
}
