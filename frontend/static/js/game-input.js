// Reading the participant's input: arrow keys or WASD to move (or to aim the sensor), E to
// switch the sensor on and off, Esc to cancel it, and the on-screen buttons.

import { state, playing, sensorAvailable } from "/static/js/game-state.js";
import { draw, renderControls, setHint } from "/static/js/game-view.js";
import { propose } from "/static/js/turn-protocol.js";

const KEY_DIRECTIONS = {
  ArrowUp: "up", ArrowRight: "right", ArrowDown: "down", ArrowLeft: "left",
  KeyW: "up", KeyD: "right", KeyS: "down", KeyA: "left",
};
const LETTER_DIRECTIONS = { w: "up", d: "right", s: "down", a: "left" };

export function toggleDetect(on) {
  if (state.busy || !playing()) return;
  const wanted = on === undefined ? !state.detect : on;
  if (wanted && !sensorAvailable()) {
    const b = state.board;
    setHint(b.sensor_left === 0 ? "No sensor uses are left in this round."
      : "Not enough steps are left to use the sensor.");
    return;
  }
  state.detect = wanted;
  setHint(wanted ? "Sensor on: choose a direction to check (Esc cancels)." : "");
  renderControls();
  draw();
}

export function onKeyDown(event) {
  if (event.ctrlKey || event.metaKey || event.altKey) return;
  const target = event.target;
  if (target && (target.isContentEditable || /^(INPUT|TEXTAREA|SELECT)$/.test(target.tagName))) return;
  const direction = KEY_DIRECTIONS[event.code] || KEY_DIRECTIONS[event.key]
    || LETTER_DIRECTIONS[(event.key || "").toLowerCase()];
  const isSensorKey = event.code === "KeyE" || (event.key || "").toLowerCase() === "e";
  if (!playing()) return;
  if (direction) {
    event.preventDefault(); // arrows must not scroll the page
    if (event.repeat || state.busy) return; // a held key does not fire a stream of moves
    propose(state.detect ? "detect" : "move", direction);
  } else if (isSensorKey) {
    event.preventDefault();
    if (event.repeat) return;
    toggleDetect();
  } else if (event.key === "Escape" && state.detect) {
    event.preventDefault();
    toggleDetect(false);
  }
}

export function onMoveClick(event) {
  const button = event.currentTarget;
  if (button.disabled || button.getAttribute("aria-disabled") === "true") return;
  propose(state.detect ? "detect" : "move", button.dataset.move);
}
