// Reading the participant's input: arrow keys or WASD to move (or to aim the sensor), E to
// switch the sensor on and off, Esc to cancel it, and the on-screen buttons. While input is
// paused (the robot is deciding, a reply is being shown, or the robot has just moved the team)
// a key or a click is not used, and the page says so.

import { state, playing, sensorUnavailableReason } from "/static/js/game-state.js";
import { draw, renderControls, setHint, pausedFeedback } from "/static/js/game-view.js";
import { propose } from "/static/js/turn-protocol.js";
import { touchOnly } from "/static/js/device.js";

const KEY_DIRECTIONS = {
  ArrowUp: "up", ArrowRight: "right", ArrowDown: "down", ArrowLeft: "left",
  KeyW: "up", KeyD: "right", KeyS: "down", KeyA: "left",
};
const LETTER_DIRECTIONS = { w: "up", d: "right", s: "down", a: "left" };
const SENSOR_ON = touchOnly()
  ? "Sensor on: tap an arrow to check that cell (tap Sensor again to cancel)."
  : "Sensor on: choose a direction to check (Esc cancels).";

export function toggleDetect(on) {
  if (!playing()) return;
  if (state.busy) {
    pausedFeedback();
    return;
  }
  const wanted = on === undefined ? !state.detect : on;
  const unavailable = sensorUnavailableReason();
  if (wanted && unavailable) {
    setHint(unavailable);
    return;
  }
  state.detect = wanted;
  setHint(wanted ? SENSOR_ON : "");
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
    if (event.repeat) return; // a held key does not fire a stream of moves
    if (state.busy) {
      pausedFeedback();
      return;
    }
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
  if (button.disabled) return;
  if (button.getAttribute("aria-disabled") === "true") {
    if (playing()) pausedFeedback();
    return;
  }
  propose(state.detect ? "detect" : "move", button.dataset.move);
}
