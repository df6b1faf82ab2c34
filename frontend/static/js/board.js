// The Frozen-Lake board as SVG: one renderer for the participant's game page and, later, an
// admin replay page. Every cell is 100 user units square and the SVG only has a viewBox, so
// it scales to whatever box the page gives it and stays crisp at any size.
//
// Nothing relies on colour alone: each cell type has its own shape (dark water hole, flag,
// dashed start ring, hatched fog with a cloud, cracks plus a warning triangle, trail dots,
// a robot glyph). Colours are from the Okabe-Ito palette.
//
//   renderBoard(svg, board, options)  draw or update the board (the avatar element persists,
//                                     so a CSS transition animates its moves)
//   legendItems(options)              what the legend explains, in order
//   renderLegend(list, items)         fill a <ul>/<ol> with swatches drawn by the same code
//   neighbour(board, cell, direction) the adjacent cell, or -1 off the map
//
// A board is the server's participant view: {rows, cols, start, goal, holes, fog, position,
// believed_slippery, visited, ...}; cells are integers r * cols + c, row 0 at the top.

const NS = "http://www.w3.org/2000/svg";
export const CELL = 100;
const FRAME = 6; // room around the grid for the outer frame

export const COLORS = Object.freeze({
  ice: "#eaf5fc",
  iceLine: "#a9c7db",
  iceGlint: "#c3def0",
  water: "#17232e",
  waterRim: "#5d7285",
  wave: "#56b4e9", // sky blue
  goalTint: "#d8efe5",
  flag: "#009e73", // bluish green
  flagEdge: "#00573f",
  pole: "#2b2f33",
  start: "#0072b2", // blue
  startText: "#0b4f7a",
  fog: "#5b6773",
  fogTint: "#c9d1d9",
  crack: "#d55e00", // vermillion
  warn: "#e69f00", // orange
  warnTint: "#fbe4cc",
  trail: "#0072b2",
  robot: "#0072b2",
  robotDark: "#063a5c",
  robotBody: "#0b4f7a",
  antenna: "#f0e442", // yellow
  stop: "#d55e00",
  sensor: "#cc79a7", // reddish purple
  safe: "#009e73",
  truth: "#cc79a7",
  ink: "#1b1f24",
});

export const DIRECTIONS = Object.freeze(["up", "right", "down", "left"]);
const DELTA = { up: [-1, 0], right: [0, 1], down: [1, 0], left: [0, -1] };

let instance = 0; // gives each SVG its own pattern ids

// --- small helpers ---------------------------------------------------------------------
function el(name, attrs = {}, children = []) {
  const node = document.createElementNS(NS, name);
  for (const [key, value] of Object.entries(attrs)) {
    if (value !== undefined && value !== null) node.setAttribute(key, String(value));
  }
  for (const child of children) if (child) node.appendChild(child);
  return node;
}

function text(content, attrs) {
  const node = el("text", attrs);
  node.textContent = content;
  return node;
}

function toSet(cells) {
  return new Set(Array.isArray(cells) ? cells : []);
}

export function rowCol(board, cell) {
  return [Math.floor(cell / board.cols), cell % board.cols];
}

/** The cell next to `cell` in `direction`, or -1 when that leaves the map. */
export function neighbour(board, cell, direction) {
  const d = DELTA[direction];
  if (!d || cell < 0) return -1;
  const [r, c] = rowCol(board, cell);
  const nr = r + d[0];
  const nc = c + d[1];
  if (nr < 0 || nc < 0 || nr >= board.rows || nc >= board.cols) return -1;
  return nr * board.cols + nc;
}

function origin(board, cell) {
  const [r, c] = rowCol(board, cell);
  return [c * CELL, r * CELL];
}

// --- the pieces (each in cell-local coordinates 0..100) ---------------------------------
function defs(prefix) {
  const hatch = el("pattern", {
    id: `${prefix}-hatch`, width: 14, height: 14, patternUnits: "userSpaceOnUse",
    patternTransform: "rotate(45)",
  }, [el("line", { x1: 0, y1: 0, x2: 0, y2: 14, stroke: COLORS.fog, "stroke-width": 3.2 })]);
  return el("defs", {}, [hatch]);
}

function drawIce() {
  return el("g", { class: "piece-ice" }, [
    el("rect", { x: 0, y: 0, width: CELL, height: CELL, fill: COLORS.ice }),
    el("path", {
      d: "M14 30 L30 14 M14 46 L46 14", stroke: COLORS.iceGlint, "stroke-width": 4,
      "stroke-linecap": "round", fill: "none",
    }),
  ]);
}

function drawHole() {
  return el("g", { class: "piece-hole" }, [
    el("ellipse", {
      cx: 50, cy: 52, rx: 37, ry: 33, fill: COLORS.water, stroke: COLORS.waterRim,
      "stroke-width": 4,
    }),
    el("path", {
      d: "M28 47 q5.5 -6 11 0 t11 0 t11 0 t11 0 M34 62 q5.5 -6 11 0 t11 0 t11 0",
      stroke: COLORS.wave, "stroke-width": 3.5, fill: "none", "stroke-linecap": "round",
    }),
  ]);
}

function drawGoal() {
  return el("g", { class: "piece-goal" }, [
    el("rect", { x: 0, y: 0, width: CELL, height: CELL, fill: COLORS.goalTint }),
    el("ellipse", { cx: 38, cy: 78, rx: 15, ry: 4.5, fill: COLORS.pole, opacity: 0.25 }),
    el("line", {
      x1: 38, y1: 78, x2: 38, y2: 12, stroke: COLORS.pole, "stroke-width": 5,
      "stroke-linecap": "round",
    }),
    el("path", {
      d: "M40 14 L80 27 L40 41 Z", fill: COLORS.flag, stroke: COLORS.flagEdge,
      "stroke-width": 2.5, "stroke-linejoin": "round",
    }),
    text("GOAL", {
      x: 50, y: 95, "text-anchor": "middle", "font-size": 15, "font-weight": 700,
      "letter-spacing": 1, fill: COLORS.flagEdge, "font-family": "system-ui, sans-serif",
    }),
  ]);
}

function drawStart() {
  return el("g", { class: "piece-start" }, [
    el("circle", {
      cx: 50, cy: 45, r: 29, fill: "none", stroke: COLORS.start, "stroke-width": 4,
      "stroke-dasharray": "8 6",
    }),
    el("circle", { cx: 50, cy: 45, r: 5, fill: COLORS.start }),
    text("START", {
      x: 50, y: 95, "text-anchor": "middle", "font-size": 15, "font-weight": 700,
      "letter-spacing": 1, fill: COLORS.startText, "font-family": "system-ui, sans-serif",
    }),
  ]);
}

function drawFog(prefix) {
  return el("g", { class: "piece-fog" }, [
    el("rect", { x: 0, y: 0, width: CELL, height: CELL, fill: COLORS.fogTint, opacity: 0.5 }),
    el("rect", {
      x: 0, y: 0, width: CELL, height: CELL, fill: `url(#${prefix}-hatch)`, opacity: 0.32,
    }),
    // a small cloud in the top-right corner
    el("path", {
      d: "M68 30 a5.5 5.5 0 0 1 1.2 -10.6 a8 8 0 0 1 15.2 -2.4 a6.4 6.4 0 0 1 4.8 13 Z",
      fill: "#ffffff", stroke: COLORS.fog, "stroke-width": 2.2, "stroke-linejoin": "round",
    }),
  ]);
}

function drawCrack() {
  return el("g", { class: "piece-slippery" }, [
    el("rect", { x: 0, y: 0, width: CELL, height: CELL, fill: COLORS.warnTint, opacity: 0.8 }),
    el("path", {
      d: "M44 16 L52 36 L42 52 L58 64 L54 88 M52 36 L70 31 L84 42 M42 52 L24 62 L16 78 " +
        "M58 64 L78 72",
      stroke: COLORS.crack, "stroke-width": 4, fill: "none", "stroke-linecap": "round",
      "stroke-linejoin": "round",
    }),
    // warning triangle, top-left
    el("path", {
      d: "M6 31 L21 6 L36 31 Z", fill: COLORS.warn, stroke: COLORS.ink, "stroke-width": 2.5,
      "stroke-linejoin": "round",
    }),
    el("line", {
      x1: 21, y1: 13.5, x2: 21, y2: 21.5, stroke: COLORS.ink, "stroke-width": 3.2,
      "stroke-linecap": "round",
    }),
    el("circle", { cx: 21, cy: 26.5, r: 1.9, fill: COLORS.ink }),
  ]);
}

function drawVisited() {
  return el("g", { class: "piece-visited" }, [
    el("circle", { cx: 50, cy: 50, r: 7, fill: COLORS.trail, opacity: 0.5 }),
  ]);
}

function drawTrueSlippery() {
  return el("g", { class: "piece-true-slippery" }, [
    el("rect", {
      x: 9, y: 9, width: 82, height: 82, rx: 6, fill: "none", stroke: COLORS.truth,
      "stroke-width": 5, "stroke-dasharray": "12 6",
    }),
    text("S", {
      x: 84, y: 86, "text-anchor": "middle", "font-size": 18, "font-weight": 800,
      fill: "#8a3b68", "font-family": "system-ui, sans-serif",
    }),
  ]);
}

function drawRobotBelief() {
  // a small robot head in the bottom-left corner: "the robot thinks this is slippery"
  return el("g", { class: "piece-robot-belief" }, [
    el("rect", {
      x: 8, y: 70, width: 24, height: 18, rx: 5, fill: COLORS.robot, stroke: COLORS.robotDark,
      "stroke-width": 2,
    }),
    el("circle", { cx: 15.5, cy: 79, r: 3, fill: "#fff" }),
    el("circle", { cx: 24.5, cy: 79, r: 3, fill: "#fff" }),
    el("line", { x1: 20, y1: 70, x2: 20, y2: 64, stroke: COLORS.robotDark, "stroke-width": 2 }),
  ]);
}

/** The robot glyph, centred in a 100x100 box. */
export function drawRobot() {
  // drawn in 0..100 and shrunk a little, so the START and GOAL labels stay readable under it
  return el("g", { class: "piece-robot", transform: "translate(50 46) scale(0.84) translate(-50 -50)" }, [
    el("ellipse", { cx: 50, cy: 88, rx: 24, ry: 4.5, fill: "#000", opacity: 0.18 }),
    el("line", {
      x1: 50, y1: 24, x2: 50, y2: 13, stroke: COLORS.robotDark, "stroke-width": 3.5,
      "stroke-linecap": "round",
    }),
    el("circle", { cx: 50, cy: 11, r: 5.5, fill: COLORS.antenna, stroke: COLORS.robotDark,
      "stroke-width": 2.5 }),
    el("rect", { x: 30, y: 63, width: 40, height: 18, rx: 6, fill: COLORS.robotBody,
      stroke: COLORS.robotDark, "stroke-width": 2.5 }),
    el("circle", { cx: 38, cy: 82, r: 5, fill: COLORS.ink }),
    el("circle", { cx: 62, cy: 82, r: 5, fill: COLORS.ink }),
    el("rect", { x: 23, y: 24, width: 54, height: 40, rx: 11, fill: COLORS.robot,
      stroke: COLORS.robotDark, "stroke-width": 3 }),
    el("circle", { cx: 39, cy: 41, r: 7.5, fill: "#fff" }),
    el("circle", { cx: 61, cy: 41, r: 7.5, fill: "#fff" }),
    el("circle", { cx: 40, cy: 42, r: 3.5, fill: COLORS.ink }),
    el("circle", { cx: 62, cy: 42, r: 3.5, fill: COLORS.ink }),
    el("rect", { x: 41, y: 52, width: 18, height: 4.5, rx: 2.25, fill: "#fff", opacity: 0.9 }),
  ]);
}

function octagon(cx, cy, r) {
  const points = [];
  for (let i = 0; i < 8; i += 1) {
    const a = Math.PI / 8 + (i * Math.PI) / 4;
    points.push(`${(cx + r * Math.cos(a)).toFixed(2)},${(cy + r * Math.sin(a)).toFixed(2)}`);
  }
  return points.join(" ");
}

function drawStop() {
  return el("g", { class: "piece-stop" }, [
    el("rect", {
      x: 4, y: 4, width: 92, height: 92, rx: 6, fill: COLORS.stop, "fill-opacity": 0.14,
      stroke: COLORS.stop, "stroke-width": 6,
    }),
    el("polygon", { points: octagon(50, 50, 27), fill: COLORS.stop, stroke: "#fff",
      "stroke-width": 3 }),
    text("STOP", {
      x: 50, y: 55.5, "text-anchor": "middle", "font-size": 15, "font-weight": 800,
      fill: "#fff", "font-family": "system-ui, sans-serif", "letter-spacing": 0.5,
    }),
  ]);
}

function drawProposed() {
  // the move the participant asked for, which the robot did not make
  return el("g", { class: "piece-proposed" }, [
    el("rect", {
      x: 6, y: 6, width: 88, height: 88, rx: 6, fill: "none", stroke: "#4f5661",
      "stroke-width": 4, "stroke-dasharray": "10 7",
    }),
  ]);
}

function drawSensorTarget() {
  return el("g", { class: "piece-sensor-target" }, [
    el("circle", { cx: 50, cy: 46, r: 25, fill: "none", stroke: COLORS.sensor,
      "stroke-width": 4.5, "stroke-dasharray": "7 5" }),
    el("path", { d: "M50 13 V25 M50 67 V79 M17 46 H29 M71 46 H83", stroke: COLORS.sensor,
      "stroke-width": 4, "stroke-linecap": "round" }),
  ]);
}

function drawSensorResult(slippery) {
  const parts = [
    el("circle", { cx: 50, cy: 50, r: 34, fill: "none", stroke: COLORS.sensor,
      "stroke-width": 5 }),
  ];
  if (!slippery) {
    parts.push(
      el("circle", { cx: 76, cy: 76, r: 15, fill: COLORS.safe, stroke: "#fff", "stroke-width": 2.5 }),
      el("path", { d: "M69 76.5 L74.5 82 L84 71", stroke: "#fff", "stroke-width": 4, fill: "none",
        "stroke-linecap": "round", "stroke-linejoin": "round" }),
    );
  }
  return el("g", { class: `piece-sensor-result ${slippery ? "is-slippery" : "is-safe"}` }, parts);
}

function drawSplash() {
  return el("g", { class: "piece-splash" }, [
    el("circle", { cx: 50, cy: 50, r: 18, fill: "none", stroke: COLORS.wave, "stroke-width": 4 }),
    el("circle", { cx: 50, cy: 50, r: 32, fill: "none", stroke: COLORS.wave, "stroke-width": 3,
      "stroke-dasharray": "6 6" }),
  ]);
}

const HIGHLIGHTS = {
  stop: drawStop,
  proposed: drawProposed,
  "sensor-target": drawSensorTarget,
  "sensor-safe": () => drawSensorResult(false),
  "sensor-slippery": () => drawSensorResult(true),
  fall: drawSplash,
};

// --- the board --------------------------------------------------------------------------
function layers(svg, board) {
  let root = svg.querySelector(":scope > g.board-root");
  const size = `${board.rows}x${board.cols}`;
  if (root && root.dataset.size === size) return root;
  while (svg.firstChild) svg.removeChild(svg.firstChild);
  instance += 1;
  const prefix = `bd${instance}`;
  svg.dataset.prefix = prefix;
  const w = board.cols * CELL;
  const h = board.rows * CELL;
  svg.setAttribute("viewBox", `${-FRAME} ${-FRAME} ${w + 2 * FRAME} ${h + 2 * FRAME}`);
  svg.setAttribute("preserveAspectRatio", "xMidYMid meet");
  svg.removeAttribute("width");
  svg.removeAttribute("height");
  svg.appendChild(defs(prefix));
  root = el("g", { class: "board-root", "data-size": size });
  root.append(
    el("rect", { class: "board-frame", x: -FRAME / 2, y: -FRAME / 2, width: w + FRAME,
      height: h + FRAME, rx: 6, fill: "none", stroke: "#6f8799", "stroke-width": FRAME }),
    el("g", { class: "layer-cells" }),
    el("g", { class: "layer-grid" }),
    el("g", { class: "layer-marks" }),
    el("g", { class: "layer-avatar" }),
  );
  svg.appendChild(root);
  // grid lines once: they never change
  const grid = root.querySelector(".layer-grid");
  const lines = [];
  for (let c = 1; c < board.cols; c += 1) lines.push(`M${c * CELL} 0 V${h}`);
  for (let r = 1; r < board.rows; r += 1) lines.push(`M0 ${r * CELL} H${w}`);
  grid.appendChild(el("path", { d: lines.join(" "), stroke: COLORS.iceLine, "stroke-width": 2,
    fill: "none" }));
  return root;
}

function cellKind(board, cell, holes) {
  if (cell === board.goal) return "goal";
  if (holes.has(cell)) return "hole";
  if (cell === board.start) return "start";
  return "ice";
}

/**
 * Draw `board` into `svg` (an empty <svg> the first time; later calls update it).
 *
 * options:
 *   avatarCell     where to draw the avatar (default board.position)
 *   animate        animate the avatar to its new cell (default true); false jumps there
 *   highlight      {cell, kind} or a list of them; kind: "stop" (an interrupted move),
 *                  "proposed" (the move the robot replaced), "sensor-target" (a cell the
 *                  sensor may check), "sensor-safe" / "sensor-slippery" (a sensor reading),
 *                  "fall" (where the team fell in)
 *   flash          true: the highlights flash a few times (CSS class "is-flashing")
 *   trueSlippery   cells that are really slippery (admin replay only: never on the
 *   robotBelieved  participant's page); cells the robot believes slippery (admin only)
 *   label          the SVG's accessible name (default: a short description of the board)
 */
export function renderBoard(svg, board, options = {}) {
  const root = layers(svg, board);
  const prefix = svg.dataset.prefix;
  const holes = toSet(board.holes);
  const fog = toSet(board.fog);
  const slippery = toSet(board.believed_slippery);
  const visited = toSet(board.visited);
  const truth = options.trueSlippery ? toSet(options.trueSlippery) : null;
  const robotBelieved = options.robotBelieved ? toSet(options.robotBelieved) : null;
  const avatarCell = options.avatarCell ?? board.position;

  const cellsLayer = root.querySelector(".layer-cells");
  const fragment = document.createDocumentFragment();
  const total = board.rows * board.cols;
  for (let cell = 0; cell < total; cell += 1) {
    const [x, y] = origin(board, cell);
    const kind = cellKind(board, cell, holes);
    const g = el("g", {
      class: `cell cell--${kind}`, transform: `translate(${x} ${y})`, "data-cell": cell,
      "data-kind": kind,
    });
    g.appendChild(kind === "goal" ? drawGoal() : drawIce());
    if (kind === "hole") g.appendChild(drawHole());
    if (kind === "start") g.appendChild(drawStart());
    // fog hides what a cell is like; once the cell is known to be slippery the cracks say more
    if (fog.has(cell)) {
      g.dataset.fog = "1";
      if (!slippery.has(cell)) g.appendChild(drawFog(prefix));
    }
    if (slippery.has(cell)) {
      g.appendChild(drawCrack());
      g.dataset.believedSlippery = "1";
    }
    if (visited.has(cell) && cell !== board.start && cell !== board.goal && cell !== avatarCell) {
      g.appendChild(drawVisited());
      g.dataset.visited = "1";
    }
    if (truth && truth.has(cell)) g.appendChild(drawTrueSlippery());
    if (robotBelieved && robotBelieved.has(cell)) g.appendChild(drawRobotBelief());
    fragment.appendChild(g);
  }
  cellsLayer.replaceChildren(fragment);

  // highlights
  const marks = root.querySelector(".layer-marks");
  const wanted = options.highlight ? [].concat(options.highlight) : [];
  const markNodes = [];
  for (const mark of wanted) {
    if (!mark || mark.cell === undefined || mark.cell < 0 || mark.cell >= total) continue;
    const draw = HIGHLIGHTS[mark.kind];
    if (!draw) continue;
    const [x, y] = origin(board, mark.cell);
    const g = el("g", {
      class: `mark mark--${mark.kind}${options.flash ? " is-flashing" : ""}`,
      transform: `translate(${x} ${y})`, "data-cell": mark.cell, "data-mark": mark.kind,
    }, [draw()]);
    markNodes.push(g);
  }
  marks.replaceChildren(...markNodes);

  placeAvatar(root, board, avatarCell, options.animate !== false);

  svg.dataset.position = String(board.position);
  svg.dataset.rows = String(board.rows);
  svg.dataset.cols = String(board.cols);
  if (board.next_seq !== undefined) svg.dataset.nextSeq = String(board.next_seq);
  if (board.status !== undefined) svg.dataset.status = String(board.status);
  svg.setAttribute("role", "img");
  svg.setAttribute("aria-label", options.label || describe(board));
  return svg;
}

function placeAvatar(root, board, cell, animate) {
  const layer = root.querySelector(".layer-avatar");
  let avatar = layer.querySelector(".board-avatar");
  if (!avatar) {
    avatar = el("g", { class: "board-avatar" }, [el("g", { class: "board-avatar__body" },
      [drawRobot()])]);
    layer.appendChild(avatar);
    animate = false;
  }
  if (cell === null || cell === undefined || cell < 0) {
    avatar.setAttribute("visibility", "hidden");
    return;
  }
  avatar.removeAttribute("visibility");
  const [x, y] = origin(board, cell);
  if (!animate) avatar.classList.add("no-transition");
  avatar.style.transform = `translate(${x}px, ${y}px)`;
  avatar.dataset.cell = String(cell);
  if (!animate) {
    avatar.getBoundingClientRect(); // apply the jump before transitions come back
    avatar.classList.remove("no-transition");
  }
}

/** The avatar's inner group (for CSS effects: nudge, fall, appear). */
export function avatarBody(svg) {
  return svg.querySelector(".board-avatar__body");
}

function describe(board) {
  const [r, c] = rowCol(board, board.position);
  const [gr, gc] = rowCol(board, board.goal);
  return `Game board, ${board.rows} rows by ${board.cols} columns. The robot is in row ${r + 1}, ` +
    `column ${c + 1}. The goal is in row ${gr + 1}, column ${gc + 1}.`;
}

/** What a cell looks like to the participant, in words (for screen-reader descriptions). */
export function describeCell(board, cell) {
  if (cell < 0) return "the edge of the lake";
  const holes = toSet(board.holes);
  const parts = [];
  if (cell === board.goal) parts.push("the goal");
  else if (holes.has(cell)) parts.push("a hole");
  else if (cell === board.start) parts.push("the start");
  else parts.push("ice");
  if (toSet(board.believed_slippery).has(cell)) parts.push("that looks slippery");
  else if (toSet(board.fog).has(cell)) parts.push("in fog");
  return parts.join(" ");
}

// --- the legend ---------------------------------------------------------------------------
const LEGEND = [
  { key: "robot", label: "You (the robot)", description: "Where you and the robot are now." },
  { key: "start", label: "Start", description: "Where every round begins, and where you go back to after a fall." },
  { key: "goal", label: "Goal", description: "Reach the flag to finish the round." },
  { key: "ice", label: "Ice", description: "Plain ice." },
  { key: "hole", label: "Hole", description: "Moving into a hole is a fall." },
  { key: "slippery", label: "Looks slippery", description: "Cracked ice you have seen or checked: stepping on slippery ice is a fall." },
  { key: "fog", label: "Fog", description: "You cannot see whether this ice is slippery." },
  { key: "visited", label: "Visited", description: "Cells you have already been on." },
];
const ADMIN_LEGEND = [
  { key: "trueSlippery", label: "Really slippery", description: "The true slippery cells (replay only)." },
  { key: "robotBelieved", label: "Robot thinks slippery", description: "The robot's belief (replay only)." },
];

/** The legend's entries: {key, label, description}. options.admin adds the replay-only marks. */
export function legendItems(options = {}) {
  const items = LEGEND.map((item) => ({ ...item }));
  if (options.admin) items.push(...ADMIN_LEGEND.map((item) => ({ ...item })));
  if (options.only) return items.filter((item) => options.only.includes(item.key));
  return items;
}

/** A 100x100 swatch of one legend entry, drawn with the board's own pieces. */
export function legendSwatch(key) {
  instance += 1;
  const prefix = `lg${instance}`;
  const svg = el("svg", { viewBox: "-3 -3 106 106", class: "legend-swatch", "aria-hidden": "true",
    focusable: "false" });
  svg.appendChild(defs(prefix));
  const g = el("g");
  g.appendChild(key === "goal" ? drawGoal() : drawIce());
  if (key === "hole") g.appendChild(drawHole());
  if (key === "start") g.appendChild(drawStart());
  if (key === "fog") g.appendChild(drawFog(prefix));
  if (key === "slippery") g.appendChild(drawCrack());
  if (key === "visited") g.appendChild(drawVisited());
  if (key === "robot") g.appendChild(drawRobot());
  if (key === "trueSlippery") g.appendChild(drawTrueSlippery());
  if (key === "robotBelieved") g.appendChild(drawRobotBelief());
  if (key === "stop") g.appendChild(drawStop());
  g.appendChild(el("rect", { x: 0, y: 0, width: CELL, height: CELL, rx: 4, fill: "none",
    stroke: "#6f8799", "stroke-width": 3 }));
  svg.appendChild(g);
  return svg;
}

/** Fill `list` (a <ul> or <ol>) with the legend: a swatch and a label per entry. */
export function renderLegend(list, items = legendItems(), options = {}) {
  const nodes = items.map((item) => {
    const li = document.createElement("li");
    li.className = "legend-item";
    li.dataset.legend = item.key;
    li.appendChild(legendSwatch(item.key));
    const label = document.createElement("span");
    label.className = "legend-label";
    label.textContent = item.label;
    li.appendChild(label);
    if (options.descriptions) {
      const description = document.createElement("span");
      description.className = "legend-description";
      description.textContent = item.description;
      li.appendChild(description);
    } else {
      li.title = item.description;
    }
    return li;
  });
  list.replaceChildren(...nodes);
  return list;
}
