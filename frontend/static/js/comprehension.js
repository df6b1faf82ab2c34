// The comprehension check. The server renders the questions (and, after a wrong try, which
// ones were wrong and the instructions to read again); this sends a try and goes to /play,
// which shows the check again, the next step, or the end page when the tries are used up.
// After a wrong try the answers that were right are filled in again (kept in this tab only),
// so the participant only answers the wrong questions anew.

import { api, goToCurrentStep, pageData } from "/static/js/net.js";
import { focusInto, refusal, setBusy, showMessage } from "/static/js/forms.js";
import { reportPageTime } from "/static/js/page-time.js";

const data = pageData();
const form = document.getElementById("comprehension");
const submit = document.getElementById("submit");
const summary = document.getElementById("error-summary");
const summaryList = document.getElementById("error-summary-list");
const formError = document.getElementById("form-error");
const items = [...form.querySelectorAll("[data-item]")];
const wrong = new Set(data.wrong || []);
const keyFor = (attempt) => `comprehension:${data.participant_code}:${data.instrument.id}:${attempt}`;
let sending = false;

function answers() {
  const result = {};
  for (const el of items) {
    const checked = el.querySelector("input[type=radio]:checked");
    if (checked) result[el.dataset.item] = checked.value;
  }
  return result;
}

function store(attempt, values) {
  try { sessionStorage.setItem(keyFor(attempt), JSON.stringify(values)); } catch { /* optional */ }
}

function stored(attempt) {
  try {
    const value = JSON.parse(sessionStorage.getItem(keyFor(attempt)) || "null");
    return value && typeof value === "object" ? value : null;
  } catch {
    return null;
  }
}

function forget() {
  try {
    for (let attempt = 1; attempt <= data.attempt; attempt += 1) sessionStorage.removeItem(keyFor(attempt));
  } catch { /* optional */ }
}

/** This try's answers so far (a reload), else the previous try's right answers. */
function restore() {
  const draft = stored(data.attempt);
  const previous = draft ? null : stored(data.attempt - 1);
  const values = draft || previous || {};
  for (const el of items) {
    const id = el.dataset.item;
    const value = values[id];
    if (typeof value !== "string" || (previous && wrong.has(id))) continue;
    for (const radio of el.querySelectorAll("input[type=radio]")) radio.checked = radio.value === value;
  }
}

// --- errors (a question left unanswered) -------------------------------------------------
function describedBy(el, withError) {
  const group = el.querySelector("[role=radiogroup]");
  const ids = [];
  if (el.dataset.wrong === "true") ids.push(`wrong-${el.dataset.item}`);
  if (withError) ids.push(`error-${el.dataset.item}`);
  if (ids.length) group.setAttribute("aria-describedby", ids.join(" "));
  else group.removeAttribute("aria-describedby");
}

function clearErrors() {
  for (const el of items) {
    el.classList.remove("has-error");
    showMessage(document.getElementById(`error-${el.dataset.item}`), "");
    describedBy(el, false);
  }
  summaryList.replaceChildren();
  summary.hidden = true;
  showMessage(formError, "");
}

function showErrors(detail) {
  clearErrors();
  const invalid = items.filter((el) => Object.hasOwn(detail, el.dataset.item));
  for (const el of invalid) {
    const message = "Please choose an answer.";
    el.classList.add("has-error");
    showMessage(document.getElementById(`error-${el.dataset.item}`), message);
    describedBy(el, true);
    const li = document.createElement("li");
    const link = document.createElement("a");
    link.href = `#q-${el.dataset.item}`;
    link.textContent = `Question ${el.dataset.number}: ${message}`;
    link.addEventListener("click", (event) => {
      event.preventDefault();
      focusInto(el.querySelector("input[type=radio]"), el);
    });
    li.append(link);
    summaryList.append(li);
  }
  const count = invalid.length;
  if (!count) {
    showMessage(formError, "Your answers could not be matched to these questions. Please reload the page and try again.");
    return;
  }
  document.getElementById("error-summary-title").textContent = count === 1
    ? "Please answer 1 more question" : `Please answer ${count} more questions`;
  summary.hidden = false;
  focusInto(invalid[0].querySelector("input[type=radio]"), invalid[0]);
}

// --- sending ------------------------------------------------------------------------------
async function onSubmit(event) {
  event.preventDefault();
  if (sending) return;
  const given = answers();
  const missing = items.filter((el) => !Object.hasOwn(given, el.dataset.item));
  if (missing.length) { // the server would refuse it too; no need to ask
    showErrors(Object.fromEntries(missing.map((el) => [el.dataset.item, "required"])));
    return;
  }
  sending = true;
  clearErrors();
  setBusy(submit, true, "Checking…");
  let reply;
  try {
    reply = await api("POST", "/api/v1/me/comprehension", { answers: given });
  } catch {
    setBusy(submit, false);
    sending = false;
    return; // net.js is already saying that the server cannot be reached
  }
  if (reply.ok) {
    const result = (reply.data && reply.data.result) || {};
    if (result.next === "retry") store(data.attempt, given); // the next try starts from these
    else forget();
    reportPageTime();
    goToCurrentStep();
    return;
  }
  const body = reply.data || {};
  if (reply.status === 422 && body.detail && typeof body.detail === "object" && !Array.isArray(body.detail)) {
    setBusy(submit, false);
    sending = false;
    showErrors(body.detail);
    return;
  }
  const message = refusal(reply); // 409: another tab moved on, or the study ended: /play knows
  if (message === null) return;
  setBusy(submit, false);
  sending = false;
  showMessage(formError, message);
  submit.focus();
}

form.addEventListener("submit", onSubmit);
form.addEventListener("change", (event) => {
  const el = event.target.closest("[data-item]");
  if (!el) return;
  store(data.attempt, answers());
  if (el.classList.contains("has-error")) { // answered now: settle it where it stands
    el.classList.remove("has-error");
    showMessage(document.getElementById(`error-${el.dataset.item}`), "");
    describedBy(el, false);
  }
});

restore();
// after a wrong try: start where it says what to read again (screen readers read it out)
const review = document.getElementById("review");
if (review) review.focus();
