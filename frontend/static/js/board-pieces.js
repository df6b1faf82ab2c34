// The board's pieces as SVG shapes, each drawn in cell-local coordinates 0..100: the board
// (board.js) and the legend's swatches (board-legend.js) use the same drawings.
//
// Nothing relies on colour alone: each cell type has its own shape (dark water hole, flag,
// dashed start ring, hatched fog with a cloud, cracks plus a warning triangle, a framed cell
// with a tick or an exclamation badge for a checked cell, trail dots, a robot glyph). Colours
// are from the Okabe-Ito palette.

import { CELL } from "/static/js/board-grid.js";

const NS = "http://www.w3.org/2000/svg";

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

let instance = 0; // gives each SVG its own pattern ids

/** A fresh id prefix for one SVG's patterns, e.g. "bd3" (one counter for every SVG). */
export function uniquePrefix(kind) {
  instance += 1;
  return `${kind}${instance}`;
}

// --- small helpers ---------------------------------------------------------------------
/** An SVG element with these attributes (null and undefined ones left out) and children. */
export function el(name, attrs = {}, children = []) {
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

// --- the pieces (each in cell-local coordinates 0..100) ---------------------------------
export function defs(prefix) {
  const hatch = el("pattern", {
    id: `${prefix}-hatch`, width: 14, height: 14, patternUnits: "userSpaceOnUse",
    patternTransform: "rotate(45)",
  }, [el("line", { x1: 0, y1: 0, x2: 0, y2: 14, stroke: COLORS.fog, "stroke-width": 3.2 })]);
  return el("defs", {}, [hatch]);
}

export function drawIce() {
  return el("g", { class: "piece-ice" }, [
    el("rect", { x: 0, y: 0, width: CELL, height: CELL, fill: COLORS.ice }),
    el("path", {
      d: "M14 30 L30 14 M14 46 L46 14", stroke: COLORS.iceGlint, "stroke-width": 4,
      "stroke-linecap": "round", fill: "none",
    }),
  ]);
}

export function drawHole() {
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

export function drawGoal() {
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

export function drawStart() {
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

/** Fog: a hatched veil (drawn under what the cell holds) and a small cloud (drawn over it). */
export function drawFog(prefix) {
  return el("g", { class: "piece-fog" }, [drawFogVeil(prefix), drawFogCloud()]);
}

export function drawFogVeil(prefix) {
  return el("g", { class: "piece-fog-veil" }, [
    el("rect", { x: 0, y: 0, width: CELL, height: CELL, fill: COLORS.fogTint, opacity: 0.5 }),
    el("rect", {
      x: 0, y: 0, width: CELL, height: CELL, fill: `url(#${prefix}-hatch)`, opacity: 0.32,
    }),
  ]);
}

export function drawFogCloud() {
  // a small cloud in the top-right corner
  return el("path", {
    class: "piece-fog-cloud",
    d: "M68 30 a5.5 5.5 0 0 1 1.2 -10.6 a8 8 0 0 1 15.2 -2.4 a6.4 6.4 0 0 1 4.8 13 Z",
    fill: "#ffffff", stroke: COLORS.fog, "stroke-width": 2.2, "stroke-linejoin": "round",
  });
}

export function drawCrack() {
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

/** A round badge in the bottom-right corner: a tick (safe) or an exclamation mark. */
function badge(safe) {
  const fill = safe ? COLORS.safe : COLORS.crack;
  const mark = safe
    ? el("path", { d: "M69 76.5 L74.5 82 L84 71", stroke: "#fff", "stroke-width": 4, fill: "none",
      "stroke-linecap": "round", "stroke-linejoin": "round" })
    : el("path", { d: "M76 68 V78 M76 84 V84.5", stroke: "#fff", "stroke-width": 4.5,
      "stroke-linecap": "round" });
  return el("g", { class: "piece-badge" }, [
    el("circle", { cx: 76, cy: 76, r: 15, fill, stroke: "#fff", "stroke-width": 2.5 }), mark,
  ]);
}

/** Ice the sensor showed safe: a solid green frame and a tick badge (kept for the round). */
export function drawCheckedSafe() {
  return el("g", { class: "piece-checked-safe" }, [
    el("rect", { x: 5, y: 5, width: 90, height: 90, rx: 6, fill: "none", stroke: COLORS.safe,
      "stroke-width": 5 }),
    badge(true),
  ]);
}

/** Ice known to be slippery (the sensor showed it, or a fall): drawn over the cracks, a solid
 * frame and an exclamation badge, so it stays apart from ice that only looks slippery. */
export function drawCheckedSlippery() {
  return el("g", { class: "piece-checked-slippery" }, [
    el("rect", { x: 5, y: 5, width: 90, height: 90, rx: 6, fill: "none", stroke: COLORS.crack,
      "stroke-width": 5 }),
    badge(false),
  ]);
}

export function drawVisited() {
  return el("g", { class: "piece-visited" }, [
    el("circle", { cx: 50, cy: 50, r: 7, fill: COLORS.trail, opacity: 0.5 }),
  ]);
}

export function drawTrueSlippery() {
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

export function drawRobotBelief() {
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

export function drawStop() {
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
  if (!slippery) parts.push(badge(true));
  return el("g", { class: `piece-sensor-result ${slippery ? "is-slippery" : "is-safe"}` }, parts);
}

function drawMoved() {
  // where the robot put the team after it took control: a bold ring around the avatar
  return el("g", { class: "piece-moved" }, [
    el("rect", { x: 3, y: 3, width: 94, height: 94, rx: 10, fill: "none", stroke: COLORS.warn,
      "stroke-width": 6 }),
    el("rect", { x: 9, y: 9, width: 82, height: 82, rx: 7, fill: "none", stroke: COLORS.ink,
      "stroke-width": 2, "stroke-dasharray": "6 5" }),
  ]);
}

function drawSplash() {
  return el("g", { class: "piece-splash" }, [
    el("circle", { cx: 50, cy: 50, r: 18, fill: "none", stroke: COLORS.wave, "stroke-width": 4 }),
    el("circle", { cx: 50, cy: 50, r: 32, fill: "none", stroke: COLORS.wave, "stroke-width": 3,
      "stroke-dasharray": "6 6" }),
  ]);
}

/** The highlight marks renderBoard draws, by kind. */
export const HIGHLIGHTS = {
  stop: drawStop,
  proposed: drawProposed,
  "sensor-target": drawSensorTarget,
  "sensor-safe": () => drawSensorResult(false),
  "sensor-slippery": () => drawSensorResult(true),
  fall: drawSplash,
  moved: drawMoved,
};
