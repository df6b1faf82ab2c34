// The ranking page: order the robots from most to least preferred, by dragging a row (mouse,
// pen or touch on the handle), with each row's "Move up"/"Move down" buttons, or with the arrow
// keys on a focused row. Every change is announced to screen readers. The dragged or focused
// row itself never leaves the DOM (its neighbours move around it), so focus and the pointer
// stay where they are. Continue with the list as it started asks first (a dialog). Rows and
// the ranking sent carry the page's opaque robot keys, which name no condition.

import { api, goToCurrentStep } from "/static/js/net.js";
import { focusInto, refusal, setBusy, showMessage } from "/static/js/forms.js";
import { reportPageTime } from "/static/js/page-time.js";

const list = document.getElementById("ranking");
const status = document.getElementById("ranking-status");
const submit = document.getElementById("submit");
const summary = document.getElementById("error-summary");
const summaryList = document.getElementById("error-summary-list");
const formError = document.getElementById("form-error");

const rows = () => [...list.querySelectorAll("[data-key]")];
const nameOf = (row) => row.querySelector(".rank-name").textContent.trim();

function refresh() {
  const all = rows();
  const n = all.length;
  all.forEach((row, index) => {
    const position = index + 1;
    row.querySelector(".rank-pos").textContent = String(position);
    row.querySelector(".rank-tag").textContent = position === 1 ? "Most preferred"
      : position === n ? "Least preferred" : "";
    row.setAttribute("aria-label", `${nameOf(row)}, position ${position} of ${n}`);
    const up = row.querySelector('[data-move="up"]');
    const down = row.querySelector('[data-move="down"]');
    // aria-disabled (not disabled): a button that just reached the end keeps the focus
    if (position === 1) up.setAttribute("aria-disabled", "true"); else up.removeAttribute("aria-disabled");
    if (position === n) down.setAttribute("aria-disabled", "true"); else down.removeAttribute("aria-disabled");
  });
}

let announceTimer = 0;
function announce(row) {
  const all = rows();
  const position = all.indexOf(row) + 1;
  const end = position === 1 ? ", most preferred" : position === all.length ? ", least preferred" : "";
  const text = `${nameOf(row)} moved to position ${position} of ${all.length}${end}.`;
  // clear first so the same sentence twice in a row is still read out
  status.textContent = "";
  clearTimeout(announceTimer);
  announceTimer = setTimeout(() => { status.textContent = text; }, 60);
}

function flash(row) {
  row.classList.add("is-moved");
  setTimeout(() => row.classList.remove("is-moved"), 700);
}

/** Put `row` at index `target` by moving the rows in between around it. */
function placeAt(row, target) {
  const all = rows();
  const from = all.indexOf(row);
  const to = Math.max(0, Math.min(all.length - 1, target));
  if (to === from) return false;
  if (to < from) {
    for (const other of all.slice(to, from).reverse()) list.insertBefore(other, row.nextSibling);
  } else {
    for (const other of all.slice(from + 1, to + 1)) list.insertBefore(other, row);
  }
  refresh();
  clearErrors();
  return true;
}

function moveBy(row, delta) {
  const from = rows().indexOf(row);
  if (placeAt(row, from + delta)) {
    flash(row);
    announce(row);
  }
}

// --- buttons and keys -------------------------------------------------------------------
list.addEventListener("click", (event) => {
  const button = event.target.closest("[data-move]");
  if (!button || button.getAttribute("aria-disabled") === "true") return;
  moveBy(button.closest("[data-key]"), button.dataset.move === "up" ? -1 : 1);
});

list.addEventListener("keydown", (event) => {
  const row = event.target;
  if (!row.matches || !row.matches("[data-key]")) return; // keys on the buttons act as usual
  const moves = { ArrowUp: -1, ArrowDown: 1, Home: -Infinity, End: Infinity };
  if (!(event.key in moves) || event.altKey || event.ctrlKey || event.metaKey) return;
  event.preventDefault();
  const from = rows().indexOf(row);
  const delta = moves[event.key];
  moveBy(row, Number.isFinite(delta) ? delta : (delta < 0 ? -from : rows().length));
});

// --- dragging ---------------------------------------------------------------------------
let drag = null;

function onPointerMove(event) {
  if (!drag || event.pointerId !== drag.pointerId) return;
  if (!drag.active) {
    if (Math.abs(event.clientY - drag.startY) < 4) return;
    drag.active = true;
    drag.row.classList.add("is-dragging");
    document.body.style.cursor = "grabbing";
  }
  event.preventDefault();
  const all = rows();
  const from = all.indexOf(drag.row);
  const y = event.clientY;
  let target = from;
  all.forEach((other, index) => {
    if (other === drag.row) return;
    // a row is taken over once the pointer is 40% of the way into it (no flicker: after the
    // swap the pointer is well inside the dragged row again)
    const rect = other.getBoundingClientRect();
    if (index < from && y <= rect.bottom - rect.height * 0.4 && index < target) target = index;
    if (index > from && y >= rect.top + rect.height * 0.4 && index > target) target = index;
  });
  placeAt(drag.row, target);
}

function endDrag(event) {
  if (!drag || event.pointerId !== drag.pointerId) return;
  const { row, active, startIndex } = drag;
  drag = null;
  window.removeEventListener("pointermove", onPointerMove);
  window.removeEventListener("pointerup", endDrag);
  window.removeEventListener("pointercancel", endDrag);
  document.body.style.cursor = "";
  if (!active) return;
  row.classList.remove("is-dragging");
  // a drag that started on a Move button must not also press it
  const swallow = (click) => { click.stopPropagation(); click.preventDefault(); };
  window.addEventListener("click", swallow, { capture: true, once: true });
  setTimeout(() => window.removeEventListener("click", swallow, { capture: true }), 0);
  if (rows().indexOf(row) !== startIndex) {
    flash(row);
    announce(row);
  }
}

list.addEventListener("pointerdown", (event) => {
  if (drag || event.button !== 0) return;
  const row = event.target.closest("[data-key]");
  if (!row) return;
  // on touch screens only the handle drags, so the page can still be scrolled with a finger
  if (event.pointerType === "touch" && !event.target.closest(".rank-handle")) return;
  drag = { row, pointerId: event.pointerId, startY: event.clientY, active: false,
    startIndex: rows().indexOf(row) };
  window.addEventListener("pointermove", onPointerMove);
  window.addEventListener("pointerup", endDrag);
  window.addEventListener("pointercancel", endDrag);
});

// no native drag of the row's text or icons, and no text selection while dragging
list.addEventListener("dragstart", (event) => event.preventDefault());

// --- errors and submission --------------------------------------------------------------
function clearErrors() {
  for (const row of rows()) {
    row.classList.remove("has-error");
    row.removeAttribute("aria-describedby");
    showMessage(document.getElementById(`error-${row.dataset.key}`), "");
  }
  summaryList.replaceChildren();
  summary.hidden = true;
}

function friendly(message) {
  const text = String(message || "");
  if (/not ranked/i.test(text)) return "This robot is missing from your ranking.";
  if (/more than once|ties/i.test(text)) return "This robot appears more than once.";
  return text ? text.charAt(0).toUpperCase() + text.slice(1) + "." : "Please check this robot.";
}

function showErrors(detail) {
  clearErrors();
  let first = null;
  for (const row of rows()) {
    const key = row.dataset.key;
    if (!Object.hasOwn(detail, key)) continue;
    const message = friendly(detail[key]);
    row.classList.add("has-error");
    row.setAttribute("aria-describedby", `error-${key}`);
    showMessage(document.getElementById(`error-${key}`), message);
    const li = document.createElement("li");
    li.textContent = `${nameOf(row)}: ${message}`;
    summaryList.append(li);
    first = first || row;
  }
  // "ranking": entries that are no robot of this page (the server never echoes them)
  const unknown = Object.keys(detail).filter((key) => !rows().some((r) => r.dataset.key === key));
  if (unknown.length || !first) {
    const li = document.createElement("li");
    li.textContent = "The ranking did not match the robots on this page. Please reload the page and try again.";
    summaryList.append(li);
  }
  summary.hidden = false;
  focusInto(first || summary, first || summary);
}

// --- the untouched list: ask first ---------------------------------------------------------
// The list starts in the participant's own random order; sent unchanged it would be a ranking
// only by accident, so the page asks (and the server refuses it unconfirmed: 409
// ranking_unchanged). The question is an in-page modal dialog: focus stays in it, Escape or
// "Let me change it" goes back to the list.
const startOrder = rows().map((r) => r.dataset.key);
const dialog = document.getElementById("unchanged-dialog");
const dialogYes = document.getElementById("unchanged-yes");
const dialogNo = document.getElementById("unchanged-no");
const dialogError = document.getElementById("unchanged-error");
const dialogOrder = document.getElementById("unchanged-order");

let sending = false;
const order = () => rows().map((r) => r.dataset.key);
const unchanged = () => order().every((key, index) => key === startOrder[index]);

function openDialog() {
  dialogOrder.replaceChildren(...rows().map((row) => {
    const li = document.createElement("li");
    li.textContent = nameOf(row);
    return li;
  }));
  showMessage(dialogError, "");
  if (!dialog.open) dialog.showModal();
  dialogNo.focus();
}

function closeDialog() {
  if (dialog.open) dialog.close();
  const first = rows()[0];
  if (first) first.focus(); // back to the list, ready to be reordered
}

dialogNo.addEventListener("click", () => { if (!sending) closeDialog(); });
dialogYes.addEventListener("click", () => send(true));
dialog.addEventListener("cancel", (event) => { // Escape
  event.preventDefault();
  if (!sending) closeDialog();
});

/** Stop showing the request as in progress; the error goes where the participant is. */
function idle(confirmed, message) {
  setBusy(confirmed ? dialogYes : submit, false);
  dialogNo.disabled = false;
  sending = false;
  if (!message) return;
  if (confirmed && dialog.open) {
    showMessage(dialogError, message);
    dialogYes.focus();
  } else {
    showMessage(formError, message);
    submit.focus();
  }
}

async function send(confirmed) {
  if (sending) return;
  sending = true;
  showMessage(formError, "");
  showMessage(dialogError, "");
  setBusy(confirmed ? dialogYes : submit, true);
  dialogNo.disabled = confirmed;
  let reply;
  try {
    reply = await api("POST", "/api/v1/me/ranking", { ranking: order(), confirm_unchanged: confirmed });
  } catch {
    idle(confirmed, ""); // net.js is already saying that the server cannot be reached
    return;
  }
  if (reply.ok) {
    reportPageTime();
    goToCurrentStep();
    return;
  }
  const body = reply.data || {};
  if (reply.status === 409 && body.error === "ranking_unchanged") {
    idle(confirmed, "");
    openDialog();
    return;
  }
  if (reply.status === 422 && body.detail && typeof body.detail === "object" && !Array.isArray(body.detail)) {
    idle(confirmed, "");
    if (dialog.open) dialog.close();
    showErrors(body.detail);
    return;
  }
  const message = refusal(reply);
  if (message === null) return; // on the way to /play (another tab moved on)
  idle(confirmed, message);
}

submit.addEventListener("click", () => {
  if (sending) return;
  if (unchanged()) openDialog();
  else send(false);
});

refresh();
