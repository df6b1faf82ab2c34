// Consent and questionnaire pages. The server renders the whole page; this adds behaviour:
// sending the answer, showing what the server says is wrong, and nothing more. Also exports the
// small helpers the ranking page shares (busy buttons, what to do with a refused request).

import { api, pageData, goToCurrentStep } from "/static/js/net.js";

const reducedMotion = () => window.matchMedia("(prefers-reduced-motion: reduce)").matches;

/** Show that a button's action is in progress (and keep it from being pressed again). */
export function setBusy(button, busy, busyText = "Saving…") {
  if (!button) return;
  if (busy) {
    if (button.dataset.label === undefined) button.dataset.label = button.textContent;
    button.disabled = true;
    button.classList.add("is-busy");
    button.setAttribute("aria-busy", "true");
    button.textContent = busyText;
  } else {
    button.disabled = false;
    button.classList.remove("is-busy");
    button.removeAttribute("aria-busy");
    if (button.dataset.label !== undefined) {
      button.textContent = button.dataset.label;
      delete button.dataset.label;
    }
  }
}

/** Put a message in an element that is hidden while empty. */
export function showMessage(el, text) {
  if (!el) return;
  el.textContent = text || "";
  el.hidden = !text;
}

/**
 * A reply that is not a success and not a per-item validation error. Returns the message to
 * show, or null when the page is leaving (the server knows a better place to be).
 */
export function refusal(reply) {
  const code = reply.data && reply.data.error;
  if (reply.status === 409) {
    // wrong page (another tab moved on), or the participation has ended: /play shows the truth
    goToCurrentStep();
    return null;
  }
  if (reply.status === 401 || (reply.status === 403 && code !== "study_closed")) {
    return "We could not find your study session. Please open the study link you were given again.";
  }
  if (reply.status >= 500) {
    return "Something went wrong on our side. Please wait a moment and try again.";
  }
  const text = reply.data && reply.data.message;
  return text ? `This could not be saved: ${text}. Please try again.`
    : "This could not be saved. Please try again.";
}

/** Scroll an element into view and move keyboard focus there. */
export function focusInto(target, scrollTarget = target) {
  if (!target) return;
  scrollTarget.scrollIntoView({ block: "center", behavior: reducedMotion() ? "auto" : "smooth" });
  target.focus({ preventScroll: true });
}

// --- consent ----------------------------------------------------------------------------
function initConsent() {
  const agree = document.getElementById("agree");
  const decline = document.getElementById("decline");
  const panel = document.getElementById("decline-panel");
  const confirm = document.getElementById("decline-confirm");
  const cancel = document.getElementById("decline-cancel");
  const error = document.getElementById("consent-error");
  let sending = false;

  async function send(agreeing, button) {
    if (sending) return;
    sending = true;
    showMessage(error, "");
    setBusy(button, true, agreeing ? "Starting…" : "Saving…");
    let reply;
    try {
      reply = await api("POST", "/api/v1/me/consent", { agree: agreeing });
    } catch {
      setBusy(button, false);
      sending = false;
      return; // net.js is already telling the participant that the server cannot be reached
    }
    if (reply.ok) {
      goToCurrentStep();
      return;
    }
    const message = refusal(reply);
    if (message === null) return;
    setBusy(button, false);
    sending = false;
    showMessage(error, message);
    button.focus();
  }

  function openPanel() {
    panel.hidden = false;
    decline.setAttribute("aria-expanded", "true");
    focusInto(panel);
  }

  function closePanel() {
    panel.hidden = true;
    decline.setAttribute("aria-expanded", "false");
    decline.focus();
  }

  agree.addEventListener("click", () => send(true, agree));
  decline.addEventListener("click", () => (panel.hidden ? openPanel() : focusInto(panel)));
  cancel.addEventListener("click", closePanel);
  confirm.addEventListener("click", () => send(false, confirm));
  panel.addEventListener("keydown", (event) => {
    if (event.key === "Escape" && !sending) closePanel();
  });
}

// --- questionnaire ----------------------------------------------------------------------
const RADIO_TYPES = new Set(["likert", "semantic_differential", "single_choice"]);

function formatNumber(text) {
  const n = Number(text);
  return Number.isFinite(n) ? String(n) : text;
}

/** The participant-facing message for one item's problem (the server's is for developers). */
function friendlyMessage(itemEl, serverMessage) {
  const type = itemEl.dataset.type;
  const message = String(serverMessage || "");
  if (/required/i.test(message)) {
    if (RADIO_TYPES.has(type)) return "Please choose an answer.";
    if (type === "number") return "Please enter a number.";
    return "Please write an answer.";
  }
  if (type === "number") {
    const min = formatNumber(itemEl.dataset.min);
    const max = formatNumber(itemEl.dataset.max);
    const kind = itemEl.dataset.integer === "true" ? "a whole number" : "a number";
    return `Please enter ${kind} between ${min} and ${max}.`;
  }
  if (type === "single_choice") return "Please choose one of the options.";
  if (RADIO_TYPES.has(type)) return "Please choose one of the points on the scale.";
  if (type === "text" && /characters/i.test(message)) {
    return `Please shorten your answer to at most ${itemEl.dataset.maxLength} characters.`;
  }
  return message ? message.charAt(0).toUpperCase() + message.slice(1) + "." : "Please check this answer.";
}

function initQuestionnaire(data) {
  const form = document.getElementById("questionnaire");
  const submit = document.getElementById("submit");
  const summary = document.getElementById("error-summary");
  const summaryList = document.getElementById("error-summary-list");
  const formError = document.getElementById("form-error");
  const instrument = data.instrument;
  const items = [...form.querySelectorAll("[data-item]")];
  const byId = new Map(items.map((el) => [el.dataset.item, el]));
  const draftKey = `questionnaire-draft:${data.participant_code}:${instrument.id}:${data.context}`;
  let sending = false;

  const inputsOf = (itemEl) => [...itemEl.querySelectorAll("input, textarea, select")];
  const groupOf = (itemEl) => itemEl.matches("[role=radiogroup]") ? itemEl
    : itemEl.querySelector("[role=radiogroup]");

  function valueOf(itemEl) {
    const type = itemEl.dataset.type;
    if (RADIO_TYPES.has(type)) {
      const checked = itemEl.querySelector("input[type=radio]:checked");
      if (!checked) return undefined;
      return type === "single_choice" ? checked.value : Number(checked.value);
    }
    const input = itemEl.querySelector("input, textarea");
    const text = input.value.trim();
    if (text === "") return undefined;
    if (type === "number") {
      const normalised = text.replace(/\s+/g, "").replace(",", ".");
      const n = Number(normalised);
      return normalised !== "" && Number.isFinite(n) ? n : text; // not a number: the server says so
    }
    return text;
  }

  function answers() {
    const result = {};
    for (const el of items) {
      const value = valueOf(el);
      if (value !== undefined) result[el.dataset.item] = value;
    }
    return result;
  }

  // Answers survive a reload (kept in this tab only, removed once they are sent).
  function saveDraft() {
    try {
      const draft = {};
      for (const el of items) {
        const type = el.dataset.type;
        if (RADIO_TYPES.has(type)) {
          const checked = el.querySelector("input[type=radio]:checked");
          if (checked) draft[el.dataset.item] = checked.value;
        } else {
          const input = el.querySelector("input, textarea");
          if (input.value !== "") draft[el.dataset.item] = input.value;
        }
      }
      sessionStorage.setItem(draftKey, JSON.stringify(draft));
    } catch { /* storage may be unavailable; the draft is only a convenience */ }
  }

  function restoreDraft() {
    let draft = null;
    try { draft = JSON.parse(sessionStorage.getItem(draftKey) || "null"); } catch { draft = null; }
    if (!draft || typeof draft !== "object") return;
    for (const [id, value] of Object.entries(draft)) {
      const el = byId.get(id);
      if (!el || typeof value !== "string") continue;
      if (RADIO_TYPES.has(el.dataset.type)) {
        for (const radio of el.querySelectorAll("input[type=radio]")) radio.checked = radio.value === value;
      } else {
        const input = el.querySelector("input, textarea");
        if (input) input.value = value;
      }
    }
  }

  function clearDraft() {
    try { sessionStorage.removeItem(draftKey); } catch { /* ignore */ }
  }

  function setItemError(itemEl, message) {
    const id = itemEl.dataset.item;
    const slot = document.getElementById(`error-${id}`);
    const group = groupOf(itemEl);
    const targets = [...inputsOf(itemEl), ...(group ? [group] : [])];
    if (message) {
      showMessage(slot, message);
      itemEl.classList.add("has-error");
      for (const t of targets) {
        t.setAttribute("aria-describedby", `error-${id}`);
        if (!t.matches("input[type=radio]")) t.setAttribute("aria-invalid", "true");
      }
    } else {
      showMessage(slot, "");
      slot.classList.remove("is-fixed");
      itemEl.classList.remove("has-error", "was-error");
      for (const t of targets) {
        t.removeAttribute("aria-describedby");
        t.removeAttribute("aria-invalid");
      }
    }
  }

  function firstInput(itemEl) {
    return itemEl.querySelector("input[type=radio]:checked") || inputsOf(itemEl)[0];
  }

  function clearErrors() {
    for (const el of items) setItemError(el, "");
    summaryList.replaceChildren();
    summary.hidden = true;
    showMessage(formError, "");
  }

  function showErrors(detail) {
    clearErrors();
    const invalid = items.filter((el) => Object.hasOwn(detail, el.dataset.item));
    const others = Object.keys(detail).filter((id) => !byId.has(id));
    for (const el of invalid) {
      const message = friendlyMessage(el, detail[el.dataset.item]);
      setItemError(el, message);
      const li = document.createElement("li");
      li.dataset.item = el.dataset.item;
      const link = document.createElement("a");
      link.href = `#q-${el.dataset.item}`;
      link.textContent = `Question ${el.dataset.number}: ${message}`;
      link.addEventListener("click", (event) => {
        event.preventDefault();
        focusInto(firstInput(el), el);
      });
      li.append(link);
      summaryList.append(li);
    }
    if (others.length) {
      showMessage(formError, "Some answers could not be matched to this questionnaire. "
        + "Please reload the page and try again.");
    }
    const count = invalid.length;
    document.getElementById("error-summary-title").textContent = count === 1
      ? "Please check 1 answer" : `Please check ${count} answers`;
    summary.hidden = count === 0;
    if (count) focusInto(firstInput(invalid[0]), invalid[0]);
  }

  function onChange(event) {
    const itemEl = event.target.closest("[data-item]");
    if (!itemEl) return;
    saveDraft();
    // Choosing an option settles that item at once, but nothing moves: its message and its
    // line in the summary keep their space until the next submission (the page must not shift
    // under the participant's pointer). A typed answer is checked at the next submission.
    if (!itemEl.classList.contains("has-error") || !RADIO_TYPES.has(itemEl.dataset.type)) return;
    const id = itemEl.dataset.item;
    itemEl.classList.remove("has-error");
    itemEl.classList.add("was-error");
    const slot = document.getElementById(`error-${id}`);
    slot.classList.add("is-fixed");
    for (const t of [...inputsOf(itemEl), groupOf(itemEl)]) {
      if (t) { t.removeAttribute("aria-describedby"); t.removeAttribute("aria-invalid"); }
    }
    summaryList.querySelector(`li[data-item="${CSS.escape(id)}"]`)?.classList.add("is-fixed");
  }

  async function onSubmit(event) {
    event.preventDefault();
    if (sending) return;
    sending = true;
    showMessage(formError, "");
    setBusy(submit, true);
    let reply;
    try {
      reply = await api("POST", `/api/v1/me/questionnaires/${encodeURIComponent(instrument.id)}`,
        { answers: answers() });
    } catch {
      setBusy(submit, false);
      sending = false;
      return;
    }
    if (reply.ok) {
      clearDraft();
      goToCurrentStep();
      return;
    }
    const body = reply.data || {};
    if (reply.status === 422 && body.error === "answers_invalid" && body.detail
        && typeof body.detail === "object") {
      setBusy(submit, false);
      sending = false;
      showErrors(body.detail);
      return;
    }
    const message = refusal(reply);
    if (message === null) return;
    setBusy(submit, false);
    sending = false;
    showMessage(formError, message);
    submit.focus();
  }

  restoreDraft();
  form.addEventListener("submit", onSubmit);
  form.addEventListener("change", onChange);
  form.addEventListener("input", onChange);
  // Enter in a one-line answer must not send the whole page half-answered.
  form.addEventListener("keydown", (event) => {
    if (event.key === "Enter" && event.target.matches("input[type=text], input[type=number]")) {
      event.preventDefault();
    }
  });
}

const data = pageData();
if (data && data.kind === "consent") initConsent();
else if (data && data.kind === "questionnaire") initQuestionnaire(data);
