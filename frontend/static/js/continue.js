// The pages that only say something and go on: a transition between the study's phases and
// the debriefing. "Continue" tells the server (POST /api/v1/me/continue), then /play shows
// the next step. A 409 means the server is already past this page (another tab): /play knows
// where the participant is.

import { api, goToCurrentStep } from "/static/js/net.js";
import { refusal, setBusy, showMessage } from "/static/js/forms.js";
import { reportPageTime } from "/static/js/page-time.js";

const button = document.getElementById("continue");
const error = document.getElementById("continue-error");
let sending = false;

button.addEventListener("click", async () => {
  if (sending) return;
  sending = true;
  showMessage(error, "");
  setBusy(button, true, "Continuing…");
  let reply;
  try {
    reply = await api("POST", "/api/v1/me/continue");
  } catch {
    setBusy(button, false); // net.js is already saying that the server cannot be reached
    sending = false;
    return;
  }
  if (reply.ok) {
    reportPageTime();
    goToCurrentStep();
    return;
  }
  const message = refusal(reply);
  if (message === null) return; // on the way to /play
  setBusy(button, false);
  sending = false;
  showMessage(error, message);
  button.focus();
});
