// The experimenter's round replay: step through a logged round with the game's own board
// renderer, showing what only an experimenter may see (the true slippery cells and the
// robot's knowledge), each proposal with the robot's answer and explanation, and the robot's
// belief about the participant's compliance over time.
//
// The data comes rendered into <script type="application/json" id="replay-data">: the
// server's replay (backend/study/participation/replay.py): {round, frames, steps, consistent, mismatches}.
// frames[0] is the board before the first turn; frames[k] the board after steps[k - 1].

import { renderBoard, renderLegend, legendItems, neighbour } from "/static/js/board.js";

const data = JSON.parse(document.getElementById("replay-data").textContent);
const frames = data.frames;
const steps = data.steps;
const last = frames.length - 1;

const ui = {
  svg: document.getElementById("replay-board"),
  slider: document.getElementById("replay-slider"),
  position: document.getElementById("replay-position"),
  step: document.getElementById("replay-step"),
  play: document.getElementById("replay-play"),
  plot: document.getElementById("replay-belief"),
  legend: document.getElementById("replay-legend"),
};

let current = 0;
let timer = null;

const LABELS = {
  no_assist: "let the move through",
  interrupt: "stopped the move",
  interrupt_explain: "stopped the move and explained",
  take_control: "took control",
  take_control_explain: "took control and explained",
};

function text(tag, content, className) {
  const node = document.createElement(tag);
  node.textContent = content;
  if (className) node.className = className;
  return node;
}

function row(list, term, value) {
  list.append(text("dt", term), text("dd", value === null || value === undefined ? "—" : String(value)));
}

/** Where the human wanted to go on `step` (for the "stop" / "proposed" marks). */
function proposedCell(board, step) {
  const [, direction] = step.human_action.split("_");
  return neighbour(board, step.pos_before, direction);
}

function highlightsFor(index) {
  if (index === 0) return [];
  const step = steps[index - 1];
  const board = frames[index].board;
  const marks = [];
  const target = proposedCell(board, step);
  if (step.robot_action.startsWith("interrupt")) marks.push({ cell: target, kind: "stop" });
  if (step.robot_action.startsWith("take_control")) marks.push({ cell: target, kind: "proposed" });
  if (step.fell) marks.push({ cell: step.human_action.startsWith("move") ? target : step.pos_after, kind: "fall" });
  return marks;
}

function describeStep(index) {
  ui.step.replaceChildren();
  if (index === 0) {
    ui.step.append(text("p", "Before the first turn. Use the controls or the arrow keys to step through the round."));
    return;
  }
  const step = steps[index - 1];
  const list = document.createElement("dl");
  list.className = "replay-facts";
  row(list, "Participant proposed", step.human_action.replace("_", " "));
  row(list, "Response to the last intervention", step.human_response.replaceAll("_", " "));
  row(list, "Robot", (LABELS[step.robot_action] || step.robot_action)
    + (step.robot_direction ? ` (${step.robot_direction})` : ""));
  row(list, "Robot's message", step.message);
  row(list, "Explanation", step.explanation);
  row(list, "Moved", `${step.pos_before} → ${step.pos_after}${step.fell ? " (fell)" : ""}`);
  row(list, "Reward this turn", step.reward);
  row(list, "Steps used after", step.steps_after);
  row(list, "Decision", `${Math.round(step.decision_ms)} ms${step.n_sims ? `, ${step.n_sims} simulations` : ""}`);
  if (step.client_rt_ms !== null) row(list, "Participant's response time", `${Math.round(step.client_rt_ms)} ms`);
  if (step.fallback) row(list, "Fallback", step.fallback);
  ui.step.append(list);
}

function show(index, { animate = false } = {}) {
  current = Math.max(0, Math.min(last, index));
  const frame = frames[current];
  renderBoard(ui.svg, frame.board, {
    animate,
    trueSlippery: frame.true_slippery,
    robotBelieved: frame.robot_believed,
    highlight: highlightsFor(current),
  });
  ui.slider.value = String(current);
  ui.position.textContent = `Turn ${current} of ${last}`;
  ui.svg.dataset.frame = String(current);
  describeStep(current);
  drawBelief();
}

// --- the belief plot: mean compliance per intervention type after each turn ---------------
const NS = "http://www.w3.org/2000/svg";
const SERIES_COLOURS = ["#0072b2", "#d55e00", "#009e73", "#cc79a7", "#e69f00"];
const series = (() => {
  const names = new Set();
  for (const step of steps) for (const name of Object.keys(step.mean_compliance || {})) names.add(name);
  return [...names];
})();

function svgEl(tag, attrs = {}, content) {
  const node = document.createElementNS(NS, tag);
  for (const [key, value] of Object.entries(attrs)) node.setAttribute(key, String(value));
  if (content !== undefined) node.textContent = content;
  return node;
}

function drawBelief() {
  if (!ui.plot) return;
  const box = ui.plot.parentElement;
  if (series.length === 0) {
    box.querySelector(".replay-belief__empty").hidden = false;
    ui.plot.hidden = true;
    return;
  }
  const W = 360, H = 160, L = 34, R = 8, T = 8, B = 24;
  const x = (i) => L + (steps.length <= 1 ? 0 : (i * (W - L - R)) / (steps.length - 1));
  const y = (v) => T + (1 - v) * (H - T - B);
  const nodes = [];
  for (const v of [0, 0.5, 1]) {
    nodes.push(svgEl("line", { x1: L, x2: W - R, y1: y(v), y2: y(v), class: "grid" }));
    nodes.push(svgEl("text", { x: L - 6, y: y(v) + 4, "text-anchor": "end" }, v.toFixed(1)));
  }
  nodes.push(svgEl("text", { x: (W + L) / 2, y: H - 4, "text-anchor": "middle" }, "turn"));
  series.forEach((name, k) => {
    const points = steps.map((step, i) => [i, step.mean_compliance ? step.mean_compliance[name] : null])
      .filter(([, v]) => v !== null && v !== undefined);
    if (points.length === 0) return;
    const path = points.map(([i, v], j) => `${j ? "L" : "M"}${x(i).toFixed(1)},${y(v).toFixed(1)}`).join(" ");
    nodes.push(svgEl("path", { d: path, fill: "none", stroke: SERIES_COLOURS[k % SERIES_COLOURS.length],
      "stroke-width": 2, "data-series": name }));
  });
  if (current > 0) {
    nodes.push(svgEl("line", { x1: x(current - 1), x2: x(current - 1), y1: T, y2: H - B, class: "cursor" }));
  }
  ui.plot.setAttribute("viewBox", `0 0 ${W} ${H}`);
  ui.plot.replaceChildren(...nodes);
  const key = box.querySelector(".replay-belief__key");
  if (key && !key.childElementCount) {
    series.forEach((name, k) => {
      const item = text("li", name.replaceAll("_", " "));
      item.style.setProperty("--series", SERIES_COLOURS[k % SERIES_COLOURS.length]);
      key.append(item);
    });
  }
}

// --- controls ------------------------------------------------------------------------------
function stop() {
  if (timer) clearInterval(timer);
  timer = null;
  ui.play.textContent = "Play";
  ui.play.setAttribute("aria-pressed", "false");
}

function play() {
  if (timer) return stop();
  if (current >= last) show(0);
  ui.play.textContent = "Pause";
  ui.play.setAttribute("aria-pressed", "true");
  timer = setInterval(() => {
    if (current >= last) return stop();
    show(current + 1, { animate: true });
  }, 700);
}

const actions = {
  first: () => show(0),
  previous: () => show(current - 1, { animate: true }),
  next: () => show(current + 1, { animate: true }),
  last: () => show(last),
};

for (const button of document.querySelectorAll("[data-replay]")) {
  button.addEventListener("click", () => {
    stop();
    actions[button.dataset.replay]();
  });
}
ui.play.addEventListener("click", play);
ui.slider.max = String(last);
ui.slider.addEventListener("input", () => { stop(); show(Number(ui.slider.value)); });
document.addEventListener("keydown", (event) => {
  if (event.target instanceof HTMLInputElement || event.target instanceof HTMLTextAreaElement) return;
  const keys = { ArrowLeft: "previous", ArrowRight: "next", Home: "first", End: "last" };
  if (keys[event.key]) {
    event.preventDefault();
    stop();
    actions[keys[event.key]]();
  }
});

renderLegend(ui.legend, legendItems({ admin: true }));
show(0);
document.body.dataset.ready = "1";
