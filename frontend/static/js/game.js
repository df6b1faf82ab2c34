// The game page: shows the participant's board, sends each proposal to the server and shows
// what the robot did. The server is the only source of truth: the page starts from the board
// rendered into page-data and replaces it with the board of every reply, so a reload restores
// everything and nothing is kept in the browser.

// Page events (shown, reload, focus lost/gained) are logged for every page by events.js.
import { api, pageData, goToCurrentStep, showNotice } from "/static/js/net.js";
import {
  renderBoard, renderLegend, legendItems, neighbour, avatarBody, describeCell, DIRECTIONS,
} from "/static/js/board.js";

const MOVE_MS = 300; // keep in step with the avatar transition in game.css
const THINKING_DELAY_MS = 200;

const KEY_DIRECTIONS = {
  ArrowUp: "up", ArrowRight: "right", ArrowDown: "down", ArrowLeft: "left",
  KeyW: "up", KeyD: "right", KeyS: "down", KeyA: "left",
};
const LETTER_DIRECTIONS = { w: "up", d: "right", s: "down", a: "left" };

const $ = (id) => document.getElementById(id);
const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));
const reducedMotion = () => window.matchMedia?.("(prefers-reduced-motion: reduce)").matches;

const data = pageData();
const state = {
  board: data.board,
  busy: true, // nothing is accepted until the first render is done
  detect: false,
  readyAt: 0,
  highlight: null,
  summaryShown: false,
};

const ui = {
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

const DEFAULT_HINT = ui.hint.textContent;

// --- formatting -------------------------------------------------------------------------
function formatNumber(value) {
  const n = Number(value);
  if (!Number.isFinite(n)) return String(value);
  return Number.isInteger(n) ? String(n) : n.toFixed(1);
}

function isLegal(kind, direction) {
  return (state.board.legal_actions || []).includes(`${kind}_${direction}`);
}

function sensorAvailable() {
  return DIRECTIONS.some((d) => isLegal("detect", d));
}

function playing() {
  return state.board.status === "playing" && !state.board.done;
}

// --- drawing ----------------------------------------------------------------------------
function draw(options = {}) {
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

function renderHud() {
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

function renderControls() {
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

function setHint(text) {
  ui.hint.textContent = text || DEFAULT_HINT;
  ui.hint.classList.toggle("is-note", Boolean(text));
}

// --- the message box --------------------------------------------------------------------
const ICONS = {
  stop: '<svg viewBox="0 0 100 100"><polygon points="61,22 78,39 78,61 61,78 39,78 22,61 22,39 39,22" fill="#d55e00" stroke="#fff" stroke-width="4"/><rect x="33" y="45" width="34" height="10" rx="3" fill="#fff"/></svg>',
  robot: '<svg viewBox="0 0 100 100"><line x1="50" y1="24" x2="50" y2="12" stroke="#063a5c" stroke-width="5" stroke-linecap="round"/><circle cx="50" cy="10" r="6" fill="#f0e442" stroke="#063a5c" stroke-width="3"/><rect x="20" y="24" width="60" height="44" rx="12" fill="#0072b2" stroke="#063a5c" stroke-width="4"/><circle cx="38" cy="44" r="8" fill="#fff"/><circle cx="62" cy="44" r="8" fill="#fff"/><rect x="30" y="72" width="40" height="16" rx="6" fill="#0b4f7a"/></svg>',
  fall: '<svg viewBox="0 0 100 100"><ellipse cx="50" cy="56" rx="38" ry="30" fill="#17232e" stroke="#5d7285" stroke-width="5"/><path d="M26 52 q6 -7 12 0 t12 0 t12 0 t12 0 M32 67 q6 -7 12 0 t12 0 t12 0" stroke="#56b4e9" stroke-width="5" fill="none" stroke-linecap="round"/></svg>',
  sensor: '<svg viewBox="0 0 100 100"><circle cx="50" cy="50" r="30" fill="none" stroke="#cc79a7" stroke-width="7" stroke-dasharray="12 8"/><path d="M50 6 V22 M50 78 V94 M6 50 H22 M78 50 H94" stroke="#cc79a7" stroke-width="7" stroke-linecap="round"/><circle cx="50" cy="50" r="8" fill="#cc79a7"/></svg>',
  goal: '<svg viewBox="0 0 100 100"><line x1="32" y1="90" x2="32" y2="10" stroke="#2b2f33" stroke-width="7" stroke-linecap="round"/><path d="M35 12 L84 28 L35 46 Z" fill="#009e73" stroke="#00573f" stroke-width="3" stroke-linejoin="round"/></svg>',
};

/**
 * Show a message: {action, tone, icon, title, text, explanation, outcome, assertive}.
 * The box keeps its size (reserved in CSS), so nothing around it moves.
 */
function showMessage(message) {
  ui.message.dataset.robotAction = message.action || "";
  ui.message.dataset.tone = message.tone || "neutral";
  ui.messageIcon.innerHTML = ICONS[message.icon] || "";
  ui.messageTitle.textContent = message.title || "";
  ui.messageHead.hidden = !message.title;
  ui.messageText.textContent = message.text || "";
  ui.explanation.textContent = message.explanation ? message.explanation : "";
  ui.explanation.hidden = !message.explanation;
  ui.outcome.textContent = message.outcome || "";
  ui.outcome.hidden = !message.outcome;
  ui.message.classList.remove("is-new");
  void ui.message.offsetWidth; // restart the entrance animation
  ui.message.classList.add("is-new");
  const spoken = [message.title, message.text, message.explanation && `Reason: ${message.explanation}`,
    message.outcome].filter(Boolean).join(" ");
  announce(spoken, message.assertive);
}

function announce(textToSay, assertive) {
  const region = assertive ? ui.assertiveRegion : ui.politeRegion;
  const other = assertive ? ui.politeRegion : ui.assertiveRegion;
  other.textContent = "";
  region.textContent = "";
  // a fresh text node a moment later, so the same sentence twice is still announced
  setTimeout(() => { region.textContent = textToSay; }, 60);
}

function fallText(board, cell, sayStart) {
  const what = (board.holes || []).includes(cell) ? "The robot fell into a hole."
    : "The ice was slippery: the robot slipped into the water.";
  return sayStart ? `${what} Back to the start.` : what;
}

/** What to say about one turn. */
function describeTurn(turn, before, after) {
  const human = turn.human_action || "";
  const [kind, direction] = human.split("_");
  const action = turn.robot_action;
  const message = { action, text: turn.message, explanation: turn.explanation || null };
  const outcomes = [];
  let fellAt = -1;
  if (turn.fell) {
    const moved = turn.robot_direction && (action === "take_control" || action === "take_control_explain")
      ? turn.robot_direction : direction;
    fellAt = neighbour(before, turn.pos_before, moved);
  }
  if (kind === "detect") {
    message.tone = "sensor";
    message.icon = "sensor";
    message.title = "Sensor result";
    if (turn.detected_slippery === true) outcomes.push("The sensor shows: that cell is slippery.");
    else if (turn.detected_slippery === false) outcomes.push("The sensor shows: that cell is safe.");
  } else if (action === "interrupt" || action === "interrupt_explain") {
    message.tone = "interrupt";
    message.icon = "stop";
    message.title = "The robot stopped your move";
    message.assertive = true;
  } else if (action === "take_control" || action === "take_control_explain") {
    message.tone = "control";
    message.icon = "robot";
    message.title = "The robot took control";
    message.assertive = true;
  } else {
    message.tone = "neutral";
  }
  if (turn.fell) {
    const titled = message.tone === "neutral";
    if (titled) {
      message.tone = "fall";
      message.icon = "fall";
      message.title = "A fall: back to the start";
    }
    outcomes.unshift(fallText(before, fellAt, !titled));
    message.assertive = true;
  }
  if (turn.reached_goal) {
    if (message.tone === "neutral") {
      message.tone = "goal";
      message.icon = "goal";
      message.title = "You reached the goal!";
    } else {
      outcomes.push("You reached the goal!");
    }
  } else if (after.done) {
    outcomes.push("No steps are left: the round is over.");
  }
  message.outcome = outcomes.join(" ");
  return { message, fellAt, kind, direction };
}

// --- readiness ----------------------------------------------------------------------------
function setBusy(busy) {
  state.busy = busy;
  document.body.dataset.ready = busy ? "0" : "1";
  ui.controls.setAttribute("aria-busy", busy ? "true" : "false"); // not on #game: its live regions must speak
  renderControls();
  if (!busy) state.readyAt = performance.now();
}

let thinkingTimer = null;
function startThinking() {
  clearTimeout(thinkingTimer);
  thinkingTimer = setTimeout(() => { ui.thinking.hidden = false; }, THINKING_DELAY_MS);
}
function stopThinking() {
  clearTimeout(thinkingTimer);
  thinkingTimer = null;
  ui.thinking.hidden = true;
}

// --- playing a turn -----------------------------------------------------------------------
async function propose(kind, direction) {
  if (state.busy || !playing()) return;
  if (!isLegal(kind, direction)) {
    if (kind === "move") setHint("You cannot move that way: it leaves the lake.");
    else setHint("The sensor cannot check that way.");
    return;
  }
  const rt = Math.max(0, Math.round(performance.now() - state.readyAt));
  const before = state.board;
  const body = { seq: before.next_seq, action: kind, direction, client_rt_ms: rt };
  state.detect = false;
  state.highlight = null;
  setHint("");
  setBusy(true);
  draw();
  startThinking();
  let reply;
  try {
    reply = await api("POST", `/api/v1/rounds/${before.round_id}/actions`, body);
  } catch {
    // api() has already told the participant it cannot reach the server; the same
    // sequence number is used again on the next try, so nothing can be applied twice
    stopThinking();
    setBusy(false);
    return;
  }
  stopThinking();
  if (reply.ok && reply.data && reply.data.board) {
    await playReply(before, reply.data);
    return;
  }
  await handleError(reply);
}

async function playReply(before, reply) {
  const { turn, board: after } = reply;
  const { message, fellAt, kind, direction } = describeTurn(turn, before, after);
  const action = turn.robot_action;
  const animate = !reducedMotion();
  showMessage(message);

  if (kind === "detect") {
    state.board = after;
    const target = neighbour(after, turn.pos_before, direction);
    state.highlight = { cell: target, kind: turn.detected_slippery ? "sensor-slippery" : "sensor-safe" };
    renderHud();
    draw({ flash: true });
  } else if (action === "interrupt" || action === "interrupt_explain") {
    const target = neighbour(before, turn.pos_before, direction);
    state.board = after;
    state.highlight = { cell: target, kind: "stop" };
    renderHud();
    draw({ flash: true });
    if (animate) await nudge(direction);
  } else {
    const takeover = action === "take_control" || action === "take_control_explain";
    const moved = takeover && turn.robot_direction ? turn.robot_direction : direction;
    const proposedCell = takeover ? neighbour(before, turn.pos_before, direction) : -1;
    const proposed = proposedCell >= 0 ? { cell: proposedCell, kind: "proposed" } : null;
    if (turn.fell) {
      // into the hole or onto the slippery cell, then back to the start
      draw({ board: before, avatarCell: fellAt, animate, highlight: proposed });
      if (animate) {
        await sleep(MOVE_MS);
        draw({ board: before, avatarCell: fellAt, highlight: [proposed, { cell: fellAt, kind: "fall" }] });
        await fallEffect();
      }
      state.board = after;
      state.highlight = proposed;
      renderHud();
      draw({ animate: false });
      if (animate) await appearEffect();
    } else {
      state.board = after;
      state.highlight = proposed;
      renderHud();
      draw({ animate });
      if (animate) await sleep(MOVE_MS + 40);
    }
  }
  settle();
}

function settle() {
  renderHud();
  if (!playing()) {
    state.detect = false;
    draw();
    setBusy(false); // the round is over: Continue is the one thing to do
    showSummary(true);
    return;
  }
  setBusy(false);
  draw();
}

async function nudge(direction) {
  const body = avatarBody(ui.svg);
  if (!body) return;
  const [dx, dy] = { up: [0, -1], right: [1, 0], down: [0, 1], left: [-1, 0] }[direction] || [0, 0];
  body.style.setProperty("--nudge-x", `${dx * 22}px`);
  body.style.setProperty("--nudge-y", `${dy * 22}px`);
  body.classList.remove("is-nudging");
  void body.getBoundingClientRect();
  body.classList.add("is-nudging");
  await sleep(420);
  body.classList.remove("is-nudging");
}

async function fallEffect() {
  const body = avatarBody(ui.svg);
  if (!body) return;
  body.classList.add("is-falling");
  await sleep(450);
}

async function appearEffect() {
  const body = avatarBody(ui.svg);
  if (!body) return;
  body.classList.remove("is-falling");
  body.classList.add("is-appearing");
  await sleep(320);
  body.classList.remove("is-appearing");
}

async function handleError(reply) {
  const error = reply.data && reply.data.error;
  if (reply.status === 409 && (error === "stale_sequence" || error === "round_over")) {
    // another tab or an earlier copy of this request moved the round on: take the server's
    // board as it is, without repeating anything
    await resync();
    return;
  }
  if (reply.status === 422 && error === "illegal_action") {
    const legal = reply.data.detail && reply.data.detail.legal_actions;
    if (Array.isArray(legal)) state.board = { ...state.board, legal_actions: legal };
    setHint("That is not possible right now. Please choose another move.");
    setBusy(false);
    draw();
    return;
  }
  if (reply.status === 409 && (error === "wrong_page" || error === "participation_ended")) {
    goToCurrentStep();
    return;
  }
  showNotice((reply.data && reply.data.message) || "Something went wrong. Please try again.");
  setBusy(false);
  draw();
}

async function resync() {
  let reply;
  try {
    reply = await api("GET", `/api/v1/rounds/${state.board.round_id}`);
  } catch {
    setBusy(false);
    return;
  }
  if (!reply.ok || !reply.data) {
    goToCurrentStep(); // the server decides what to show
    return;
  }
  state.board = reply.data;
  state.highlight = null;
  showMessage({ text: "The game was brought up to date. Choose your next move.", tone: "neutral" });
  renderHud();
  draw({ animate: false });
  settle();
}

// --- the end of the round -----------------------------------------------------------------
function showSummary(moveFocus) {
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

async function continueOn() {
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

// --- input --------------------------------------------------------------------------------
function toggleDetect(on) {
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

function onKeyDown(event) {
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

function onMoveClick(event) {
  const button = event.currentTarget;
  if (button.disabled || button.getAttribute("aria-disabled") === "true") return;
  propose(state.detect ? "detect" : "move", button.dataset.move);
}

// --- start ---------------------------------------------------------------------------------
function start() {
  renderLegend(ui.legend, legendItems());
  for (const button of ui.moveButtons) button.addEventListener("click", onMoveClick);
  ui.sensorToggle.addEventListener("click", () => {
    if (ui.sensorToggle.getAttribute("aria-disabled") === "true") return;
    toggleDetect();
  });
  ui.continueButton.addEventListener("click", continueOn);
  document.addEventListener("keydown", onKeyDown);
  // coming back through the browser's history shows an old copy of the page: ask the server
  window.addEventListener("pageshow", (event) => { if (event.persisted) window.location.reload(); });

  renderHud();
  draw({ animate: false });
  if (state.board.next_seq > 1 && playing()) {
    showMessage({ text: "Welcome back: the game is just as you left it. Choose your next move.", tone: "neutral" });
  }
  settle();
}

start();
