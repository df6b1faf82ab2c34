// The game page's state and the elements it writes to. The server is the only source of
// truth: `state.board` starts as the board rendered into page-data and is replaced by the
// board of every reply; the rest is what the page is doing right now.

import { pageData } from "/static/js/net.js";
import { DIRECTIONS } from "/static/js/board.js";

export const $ = (id) => document.getElementById(id);
export const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));
export const reducedMotion = () => window.matchMedia?.("(prefers-reduced-motion: reduce)").matches;

const data = pageData();
export const state = {
  board: data.board,
  busy: true, // nothing is accepted until the first render is done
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

export function playing() {
  return state.board.status === "playing" && !state.board.done;
}
