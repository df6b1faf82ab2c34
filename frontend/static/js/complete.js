// The completion page: copy the completion code, and (when the study sends participants back
// to the recruitment site) a visible countdown before the automatic redirect, which the
// participant can skip ("Continue now") or stop ("Stay on this page").

import { pageData } from "/static/js/net.js";

const REDIRECT_SECONDS = 10;
const data = pageData() || {};
const codeEl = document.getElementById("completion-code");
const copyButton = document.getElementById("copy-code");
const copyStatus = document.getElementById("copy-status");

function selectCode() {
  const range = document.createRange();
  range.selectNodeContents(codeEl);
  const selection = window.getSelection();
  selection.removeAllRanges();
  selection.addRange(range);
}

function legacyCopy() {
  selectCode();
  try {
    return document.execCommand("copy");
  } catch {
    return false;
  }
}

let statusTimer = 0;
function say(text, keep = false) {
  clearTimeout(statusTimer);
  copyStatus.textContent = text;
  if (!keep) statusTimer = setTimeout(() => { copyStatus.textContent = ""; }, 6000);
}

copyButton.addEventListener("click", async () => {
  const code = codeEl.textContent.trim();
  let copied = false;
  if (navigator.clipboard && window.isSecureContext) {
    try {
      await navigator.clipboard.writeText(code);
      copied = true;
    } catch {
      copied = false;
    }
  }
  if (!copied) copied = legacyCopy();
  if (copied) {
    say("Copied. You can now paste the code where you were asked for it.");
  } else {
    selectCode();
    say("The code is selected: press Ctrl+C (or ⌘+C on a Mac) to copy it.", true);
  }
});

// --- redirect ----------------------------------------------------------------------------
function safeUrl(url) {
  try {
    const parsed = new URL(url, window.location.href);
    return parsed.protocol === "https:" || parsed.protocol === "http:" ? parsed.href : null;
  } catch {
    return null;
  }
}

const countdown = document.getElementById("redirect-countdown");
const target = data.redirect_url ? safeUrl(data.redirect_url) : null;
if (countdown && target) {
  const unit = document.getElementById("redirect-unit");
  const message = document.getElementById("redirect-message");
  const cancel = document.getElementById("redirect-cancel");
  const deadline = Date.now() + REDIRECT_SECONDS * 1000;
  let timer = 0;

  const show = (seconds) => {
    countdown.textContent = String(seconds);
    unit.textContent = seconds === 1 ? "second" : "seconds";
  };

  const tick = () => {
    const left = Math.max(0, Math.ceil((deadline - Date.now()) / 1000));
    show(left);
    if (left === 0) {
      clearInterval(timer);
      window.location.assign(target);
    }
  };

  show(REDIRECT_SECONDS);
  timer = setInterval(tick, 250);

  cancel.addEventListener("click", () => {
    clearInterval(timer);
    message.textContent = "The automatic redirect has stopped. Select “Continue now” when you are ready.";
    cancel.hidden = true;
    document.getElementById("continue-now").focus();
  });
}
