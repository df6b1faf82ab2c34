// What the game page shows of its state: the board (with the sensor's possible targets), the
// words beside it for screen readers, the HUD, the controls, the hint line and the
// "Robot is thinking" pill.

import { renderBoard, neighbour, describeCell, DIRECTIONS } from "/static/js/board.js";
import {
  state, ui, DEFAULT_HINT, formatNumber, isLegal, sensorAvailable, playing,
} from "/static/js/game-state.js";

const THINKING_DELAY_MS = 200;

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

export function renderHud() {
  const b = state.board;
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

export function setHint(text) {
  ui.hint.textContent = text || DEFAULT_HINT;
  ui.hint.classList.toggle("is-note", Boolean(text));
}

// --- readiness ----------------------------------------------------------------------------
export function setBusy(busy) {
  state.busy = busy;
  document.body.dataset.ready = busy ? "0" : "1";
  ui.controls.setAttribute("aria-busy", busy ? "true" : "false"); // not on #game: its live regions must speak
  renderControls();
  if (!busy) state.readyAt = performance.now();
}

let thinkingTimer = null;
export function startThinking() {
  clearTimeout(thinkingTimer);
  thinkingTimer = setTimeout(() => { ui.thinking.hidden = false; }, THINKING_DELAY_MS);
}
export function stopThinking() {
  clearTimeout(thinkingTimer);
  thinkingTimer = null;
  ui.thinking.hidden = true;
}
