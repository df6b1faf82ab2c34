// The end of the round: the summary laid over the board, and Continue to the next page.

import { api, goToCurrentStep } from "/static/js/net.js";
import { $, state, ui, formatNumber } from "/static/js/game-state.js";
import { announce } from "/static/js/robot-message.js";

export function showSummary(moveFocus) {
  const b = state.board;
  const s = b.summary || {
    reached_goal: b.reached_goal, steps_used: b.steps_used, falls: b.falls,
    detections: b.detections, score: b.score,
  };
  $("summary-title").textContent = s.reached_goal ? "You reached the goal!" : "The round is over";
  $("summary-goal").textContent = s.reached_goal ? "Yes" : "No";
  $("summary-steps").textContent = `${s.steps_used} of ${b.max_steps}`;
  $("summary-falls").textContent = String(s.falls);
  $("summary-detections").textContent = String(s.detections);
  $("summary-score").textContent = formatNumber(s.score);
  ui.summary.hidden = false;
  ui.summary.classList.toggle("is-entering", Boolean(moveFocus));
  ui.game.dataset.status = "finished";
  if (!state.summaryShown) {
    state.summaryShown = true;
    const words = `${s.reached_goal ? "You reached the goal." : "The round is over."} ` +
      `Steps used: ${s.steps_used}. Falls: ${s.falls}. Sensor uses: ${s.detections}. ` +
      `Score: ${formatNumber(s.score)}.`;
    setTimeout(() => announce(words, false), 1200);
  }
  ui.continueButton.focus({ preventScroll: false });
}

export async function continueOn() {
  if (ui.continueButton.disabled) return;
  ui.continueButton.disabled = true;
  ui.continueButton.classList.add("is-busy");
  ui.continueError.hidden = true;
  let reply;
  try {
    reply = await api("POST", "/api/v1/me/continue");
  } catch {
    ui.continueButton.disabled = false;
    ui.continueButton.classList.remove("is-busy");
    return;
  }
  if (reply.ok || reply.status === 409) {
    goToCurrentStep(); // 409: the server is already past this round
    return;
  }
  ui.continueButton.disabled = false;
  ui.continueButton.classList.remove("is-busy");
  ui.continueError.textContent = (reply.data && reply.data.message) || "Something went wrong. Please try again.";
  ui.continueError.hidden = false;
  ui.continueButton.focus();
}
