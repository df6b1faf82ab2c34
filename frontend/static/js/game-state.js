// The game page's state and the elements it writes to. The server is the only source of
// truth: `state.board` starts as the board rendered into page-data and is replaced by the
// board of every reply; the rest is what the page is doing right now.

import { pageData } from "/static/js/net.js";
import { DIRECTIONS, neighbour } from "/static/js/board.js";
import { applyTouchWording } from "/static/js/device.js";

export const $ = (id) => document.getElementById(id);
export const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));
export const reducedMotion = () => window.matchMedia?.("(prefers-reduced-motion: reduce)").matches;

const data = pageData();
export const state = {
  board: data.board,
  busy: true, // nothing is accepted until the first render is done
  // why input is paused while busy: "thinking" (the robot decides), "animating" (a reply is
  // being shown) or "moved" (the robot took control: a short look at the new position)
  pause: null,
  poked: false, // a key or button was pressed while paused (and was not used)
  detect: false,
  readyAt: 0,
  highlight: null,
  summaryShown: false,
};

export const ui = {
  game: $("game"),
  svg: $("board"),
  surroundings: $("board-surroundings"),
  steps: $("hud-steps"),
  score: $("hud-score"),
  falls: $("hud-falls"),
  sensor: $("hud-sensor"),
  message: $("robot-message"),
  messageHead: $("robot-message-head"),
  messageIcon: $("robot-message-icon"),
  messageTitle: $("robot-message-title"),
  messageText: $("robot-message-text"),
  explanation: $("robot-explanation"),
  outcome: $("robot-outcome"),
  thinking: $("thinking"),
  controls: $("controls"),
  moveButtons: [...document.querySelectorAll("[data-move]")],
  sensorToggle: $("sensor-toggle"),
  sensorCount: $("sensor-count"),
  hint: $("controls-hint"),
  legend: $("legend"),
  summary: $("round-summary"),
  continueButton: $("continue"),
  continueError: $("continue-error"),
  politeRegion: $("announce-polite"),
  assertiveRegion: $("announce-assertive"),
};

applyTouchWording(); // a touch-only device: "tap an arrow", not "arrow keys"
export const DEFAULT_HINT = ui.hint.textContent;

// --- questions about the board ------------------------------------------------------------
export function formatNumber(value) {
  const n = Number(value);
  if (!Number.isFinite(n)) return String(value);
  return Number.isInteger(n) ? String(n) : n.toFixed(1);
}

export function isLegal(kind, direction) {
  return (state.board.legal_actions || []).includes(`${kind}_${direction}`);
}

export function sensorAvailable() {
  return DIRECTIONS.some((d) => isLegal("detect", d));
}

/** Why the sensor cannot be used now, in words; null when it can. */
export function sensorUnavailableReason() {
  if (sensorAvailable()) return null;
  const b = state.board;
  if (b.sensor_left === 0) return "No sensor uses are left in this round.";
  if (b.max_steps - b.steps_used < (b.detection_steps ?? 1)) {
    return "Not enough steps are left to use the sensor.";
  }
  return "Nothing next to you needs the sensor: those cells are holes, the start, the goal or already known.";
}

// why the sensor can tell nothing about a cell (the server's reasons, in its words)
const SENSOR_KNOWN = {
  hole: "it is a hole", start: "it is the start", goal: "it is the goal",
  visited: "you have already been on it", known: "you already know whether it is slippery",
};

/** Why the sensor cannot check the cell in `direction`, in words. */
export function sensorRefusal(direction) {
  const b = state.board;
  const cell = neighbour(b, b.position, direction);
  if (cell < 0) return "The sensor cannot check beyond the edge of the lake.";
  const reason = (b.holes || []).includes(cell) ? "hole" : cell === b.start ? "start"
    : cell === b.goal ? "goal" : (b.visited || []).includes(cell) ? "visited"
      : [...(b.known_slippery || []), ...(b.checked_safe || [])].includes(cell) ? "known" : null;
  if (!reason) return "The sensor cannot check that way right now.";
  return `The sensor cannot tell you anything new about that cell: ${SENSOR_KNOWN[reason]}.`;
}

export function playing() {
  return state.board.status === "playing" && !state.board.done;
}
