// The Frozen-Lake board as SVG: one renderer for the participant's game page and, later, an
// admin replay page. Every cell is 100 user units square and the SVG only has a viewBox, so
// it scales to whatever box the page gives it and stays crisp at any size.
//
// This module lays the board out; the pieces it places are drawn by board-pieces.js, the
// cells are numbered by board-grid.js and the legend is board-legend.js. Other pages import
// all of it from here:
//
//   renderBoard(svg, board, options)  draw or update the board (the avatar element persists,
//                                     so a CSS transition animates its moves)
//   legendItems(options)              what the legend explains, in order
//   renderLegend(list, items)         fill a <ul>/<ol> with swatches drawn by the same code
//   neighbour(board, cell, direction) the adjacent cell, or -1 off the map
//
// A board is the server's participant view: {rows, cols, start, goal, holes, fog, position,
// believed_slippery, visited, known_slippery, checked_safe, ...}; cells are integers
// r * cols + c, row 0 at the top.
//
// Fog covers the cells whose truth the participant does not know yet: a cell they walked on,
// fell into or checked is drawn as seen. In fog they still see what they see (the paper's fog
// reduces visibility, it does not blank it out): cracks they notice there are drawn as
// everywhere else, under the fog's cloud. Holes are always visible, fog or not.

import { CELL, rowCol, origin, toSet } from "/static/js/board-grid.js";
import {
  COLORS, HIGHLIGHTS, el, uniquePrefix, defs, drawIce, drawHole, drawGoal, drawStart, drawFogVeil,
  drawFogCloud, drawCrack, drawCheckedSafe, drawCheckedSlippery, drawVisited, drawTrueSlippery,
  drawRobotBelief, drawRobot,
} from "/static/js/board-pieces.js";

export { CELL, DIRECTIONS, rowCol, neighbour } from "/static/js/board-grid.js";
export { COLORS, drawRobot } from "/static/js/board-pieces.js";
export { legendItems, legendSwatch, renderLegend } from "/static/js/board-legend.js";

const FRAME = 6; // room around the grid for the outer frame

// --- the board --------------------------------------------------------------------------
function layers(svg, board) {
  let root = svg.querySelector(":scope > g.board-root");
  const size = `${board.rows}x${board.cols}`;
  if (root && root.dataset.size === size) return root;
  while (svg.firstChild) svg.removeChild(svg.firstChild);
  const prefix = uniquePrefix("bd");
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

/** The cells whose truth the participant knows: walked on, known slippery, checked safe. */
function knownCells(board) {
  return {
    visited: toSet(board.visited),
    slippery: toSet(board.known_slippery),
    safe: toSet(board.checked_safe),
  };
}

function knownCell(knowledge, cell) {
  return knowledge.visited.has(cell) || knowledge.slippery.has(cell) || knowledge.safe.has(cell);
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
  const knowledge = knownCells(board);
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
    const known = knownCell(knowledge, cell);
    const fogged = fog.has(cell) && !known;
    g.appendChild(kind === "goal" ? drawGoal() : drawIce());
    if (fogged) {
      g.dataset.fog = "1";
      g.appendChild(drawFogVeil(prefix));
    }
    if (kind === "hole") g.appendChild(drawHole());
    if (kind === "start") g.appendChild(drawStart());
    if (slippery.has(cell)) {
      g.appendChild(drawCrack());
      g.dataset.believedSlippery = "1";
    }
    if (kind === "ice" && knowledge.slippery.has(cell)) {
      g.appendChild(drawCheckedSlippery());
      g.dataset.checked = "slippery";
    } else if (kind === "ice" && knowledge.safe.has(cell)) {
      g.appendChild(drawCheckedSafe());
      g.dataset.checked = "safe";
    }
    if (knowledge.visited.has(cell)) {
      g.dataset.visited = "1";
      if (cell !== board.start && cell !== board.goal && cell !== avatarCell) {
        g.appendChild(drawVisited());
      }
    }
    // the avatar's cell shows no cloud, so nothing peeks out around the robot
    if (fogged && cell !== avatarCell) g.appendChild(drawFogCloud());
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
  const knowledge = knownCells(board);
  const fogged = toSet(board.fog).has(cell) && !knownCell(knowledge, cell);
  const parts = [];
  if (cell === board.goal) parts.push("the goal");
  else if (holes.has(cell)) parts.push("a hole");
  else if (cell === board.start) parts.push("the start");
  else if (knowledge.slippery.has(cell)) parts.push("ice checked slippery");
  else if (knowledge.safe.has(cell)) parts.push("ice checked safe");
  else if (knowledge.visited.has(cell)) parts.push("ice you have been on");
  else parts.push("ice");
  if (!knowledge.slippery.has(cell) && toSet(board.believed_slippery).has(cell)) {
    parts.push("that looks slippery");
  }
  if (fogged) parts.push("in fog");
  return parts.join(" ");
}
