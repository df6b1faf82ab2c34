// What the game page shows of its state: the board (with the sensor's possible targets), the
// words beside it for screen readers, the HUD, the controls, the hint line, the
// "Robot is thinking" pill and what a key press while input is paused gets back.

import { renderBoard, neighbour, describeCell, DIRECTIONS } from "/static/js/board.js";
import {
  state, ui, DEFAULT_HINT, formatNumber, isLegal, sensorAvailable, sensorUnavailableReason,
  playing,
} from "/static/js/game-state.js";
import { announce } from "/static/js/robot-message.js";

const THINKING_DELAY_MS = 200;
export const MOVED_HINT = "The robot moved you: look before your next move.";
const PAUSE_NOTES = {
  thinking: "Please wait: the robot is still deciding. That press was not used.",
  moved: `${MOVED_HINT} That press was not used.`,
  animating: "Wait a moment: the last move is still being shown. That press was not used.",
};

// --- drawing ----------------------------------------------------------------------------
export function draw(options = {}) {
  const board = options.board || state.board;
  const sensing = state.detect && !state.busy && playing() && !options.board;
  const marks = options.highlight !== undefined ? options.highlight : (sensing ? null : state.highlight);
  const highlight = marks ? [].concat(marks).filter(Boolean) : [];
  if (sensing) {
    for (const d of DIRECTIONS) {
      if (isLegal("detect", d)) highlight.push({ cell: neighbour(board, board.position, d), kind: "sensor-target" });
    }
  }
  renderBoard(ui.svg, board, {
    avatarCell: options.avatarCell,
    animate: options.animate,
    highlight,
    flash: options.flash,
  });
  if (!options.board) describeSurroundings();
}

function describeSurroundings() {
  const b = state.board;
  const around = DIRECTIONS.map((d) => `${d}: ${describeCell(b, neighbour(b, b.position, d))}`);
  ui.surroundings.textContent = `Next to you: ${around.join("; ")}.`;
}

/** The HUD for `board` (default: the current one; a reply's board while its turn plays, so
 * the numbers change together with the message). */
export function renderHud(board = state.board) {
  const b = board;
  ui.steps.textContent = `${b.steps_used} / ${b.max_steps}`;
  ui.steps.dataset.value = String(b.steps_used);
  ui.score.textContent = formatNumber(b.score);
  ui.score.dataset.value = String(b.score);
  ui.falls.textContent = String(b.falls);
  ui.falls.dataset.value = String(b.falls);
  const left = b.sensor_left === null || b.sensor_left === undefined ? "unlimited" : String(b.sensor_left);
  ui.sensor.textContent = left;
  ui.sensor.dataset.value = left;
  ui.sensorCount.textContent = left === "unlimited" ? "(unlimited)" : `(${left} left)`;
  ui.game.dataset.status = b.status;
  ui.svg.dataset.nextSeq = String(b.next_seq);
}

export function renderControls() {
  const live = playing();
  const mode = state.detect ? "detect" : "move";
  for (const button of ui.moveButtons) {
    const direction = button.dataset.move;
    const legal = live && isLegal(mode, direction);
    setEnabled(button, legal);
    button.setAttribute("aria-label", state.detect ? `Use the sensor on the cell ${
      { up: "above you", right: "to your right", down: "below you", left: "to your left" }[direction]}`
      : `Move ${direction}`);
  }
  setEnabled(ui.sensorToggle, live && sensorAvailable());
  const why = live ? sensorUnavailableReason() : null;
  if (why) ui.sensorToggle.title = why;
  else ui.sensorToggle.removeAttribute("title");
  ui.sensorToggle.setAttribute("aria-pressed", state.detect ? "true" : "false");
  ui.controls.dataset.mode = mode;
  const busy = state.busy;
  ui.controls.classList.toggle("is-busy", busy);
  for (const button of [...ui.moveButtons, ui.sensorToggle]) {
    if (busy && !button.disabled) button.setAttribute("aria-disabled", "true");
    else button.removeAttribute("aria-disabled");
  }
}

/** Enable or disable a control; a control losing focus to `disabled` hands it on. */
function setEnabled(button, enabled) {
  if (button.disabled === !enabled) return;
  const hadFocus = document.activeElement === button;
  button.disabled = !enabled;
  if (hadFocus && !enabled) {
    // not onto another move button: a second Enter press must not make a different move
    document.getElementById("main")?.focus({ preventScroll: true });
  }
}

/** The hint line: `text` as a note (or the default hint); tone "moved" makes it stand out. */
export function setHint(text, tone = "") {
  ui.hint.textContent = text || DEFAULT_HINT;
  ui.hint.classList.toggle("is-note", Boolean(text));
  ui.hint.dataset.tone = text ? tone : "";
}

// --- readiness ----------------------------------------------------------------------------
/** Accept input again (busy false), or pause it; `reason` says why (see state.pause). */
export function setBusy(busy, reason = "animating") {
  state.busy = busy;
  state.pause = busy ? reason : null;
  document.body.dataset.ready = busy ? "0" : "1";
  ui.controls.setAttribute("aria-busy", busy ? "true" : "false"); // not on #game: its live regions must speak
  ui.controls.dataset.paused = busy ? reason : "";
  renderControls();
  if (!busy) state.readyAt = performance.now();
}

/** Say why a key press or a click while input is paused was not used (never drop it
 * silently). */
export function pausedFeedback() {
  const reason = state.pause && PAUSE_NOTES[state.pause] ? state.pause : "animating";
  state.poked = true;
  setHint(PAUSE_NOTES[reason], reason === "moved" ? "moved" : "");
  if (reason === "thinking") showThinking();
  for (const node of [ui.controls, ui.thinking]) {
    node.classList.remove("is-poked");
    void node.offsetWidth; // restart the pulse
    node.classList.add("is-poked");
  }
  announce(PAUSE_NOTES[reason], false, { keepOther: true });
}

/** After a pause in which a key was pressed: say that input is accepted again. */
export function readyAfterPoke(robotMoved) {
  if (!state.poked) return;
  state.poked = false;
  setHint(`${robotMoved ? `${MOVED_HINT} ` : ""}Ready: choose your next move.`,
    robotMoved ? "moved" : "");
}

let thinkingTimer = null;
function showThinking() {
  clearTimeout(thinkingTimer);
  thinkingTimer = null;
  if (!ui.thinking.hidden) return;
  ui.thinking.hidden = false;
  announce("The robot is thinking. Your moves are paused until it answers.", false, { keepOther: true });
}
export function startThinking() {
  clearTimeout(thinkingTimer);
  thinkingTimer = setTimeout(showThinking, THINKING_DELAY_MS);
}
export function stopThinking() {
  clearTimeout(thinkingTimer);
  thinkingTimer = null;
  ui.thinking.hidden = true;
  ui.thinking.classList.remove("is-poked");
}
