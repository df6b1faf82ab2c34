// The one way the pages talk to the server. A request that fails on the network (or gets a
// 502/503/504 from a proxy) is retried with the same body, so a move keeps its sequence number
// and the server's idempotency makes the retry safe; meanwhile a small notice says we are
// reconnecting. Other answers (2xx, 4xx) come back to the caller as they are.

const RETRY_STATUSES = new Set([502, 503, 504]);
const notice = () => document.getElementById("notice");

export function showNotice(text) {
  const el = notice();
  if (!el) return;
  // a page may offer a place for it (the game page: beside the board, never over it)
  const slot = document.getElementById("notice-slot");
  if (slot && el.parentElement !== slot) slot.appendChild(el);
  el.textContent = text;
  el.hidden = false;
}

export function hideNotice() {
  const el = notice();
  if (el) el.hidden = true;
}

const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));

/**
 * Send a JSON request. Resolves to {ok, status, data}; never rejects for HTTP errors.
 * options.retries: how many times to retry a network failure (default: keep trying for
 * about two minutes).
 */
export async function api(method, path, body, options = {}) {
  const retries = options.retries ?? 40;
  let attempt = 0;
  for (;;) {
    try {
      const response = await fetch(path, {
        method,
        headers: body === undefined ? {} : { "Content-Type": "application/json" },
        body: body === undefined ? undefined : JSON.stringify(body),
        credentials: "same-origin",
      });
      if (RETRY_STATUSES.has(response.status) && attempt < retries) {
        throw new Error(`retryable status ${response.status}`);
      }
      const text = await response.text();
      let data = null;
      try { data = text ? JSON.parse(text) : null; } catch { data = { error: "bad_reply", message: text }; }
      if (attempt > 0) hideNotice();
      return { ok: response.ok, status: response.status, data };
    } catch (error) {
      if (attempt >= retries) {
        showNotice("We cannot reach the server. Please check your connection and reload the page.");
        throw error;
      }
      attempt += 1;
      showNotice("Reconnecting…");
      await sleep(Math.min(250 * 2 ** Math.min(attempt, 4), 3000));
    }
  }
}

/** The page's data, rendered by the server into <script id="page-data">. */
export function pageData() {
  const el = document.getElementById("page-data");
  return el ? JSON.parse(el.textContent) : null;
}

/** Go to the participant's current step (the server decides which). */
export function goToCurrentStep() {
  window.location.assign("/play");
}

/** Log a page event (page shown, reload, focus lost, ...); failures are ignored. */
export function logEvent(kind, detail = {}) {
  const data = pageData();
  const page = data ? data.kind : null;
  fetch("/api/v1/me/events", {
    method: "POST",
    headers: { "Content-Type": "application/json" },
    body: JSON.stringify({ kind, page, detail, client_time: new Date().toISOString() }),
    credentials: "same-origin",
    keepalive: true,
  }).catch(() => {});
}
