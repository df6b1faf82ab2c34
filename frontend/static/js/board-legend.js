// The board's legend: what each piece means, with a swatch drawn by the board's own code.
//
//   legendItems(options)              what the legend explains, in order
//   legendSwatch(key)                 one entry's swatch, a small SVG
//   renderLegend(list, items)         fill a <ul>/<ol> with swatches and labels

import { CELL } from "/static/js/board-grid.js";
import {
  el, uniquePrefix, defs, drawIce, drawHole, drawGoal, drawStart, drawFog, drawCrack, drawVisited,
  drawCheckedSafe, drawCheckedSlippery, drawRobot, drawTrueSlippery, drawRobotBelief, drawStop,
} from "/static/js/board-pieces.js";

const LEGEND = [
  { key: "robot", label: "You (the robot)", description: "Where you and the robot are now." },
  { key: "start", label: "Start", description: "Where every round begins, and where you go back to after a fall." },
  { key: "goal", label: "Goal", description: "Reach the flag to finish the round." },
  { key: "ice", label: "Ice", description: "Plain ice." },
  { key: "hole", label: "Hole", description: "Moving into a hole is a fall. Holes are always visible, also in fog." },
  { key: "slippery", label: "Looks slippery", description: "You saw cracks here: stepping on slippery ice is a fall. What you see can be wrong." },
  { key: "checkedSlippery", label: "Checked: slippery", description: "The sensor (or a fall) showed this ice is slippery. That is certain." },
  { key: "checkedSafe", label: "Checked: safe", description: "The sensor showed this ice is safe. That is certain." },
  { key: "fog", label: "Fog", description: "Hard to see: in fog you often miss slippery ice, and cracks you see can be wrong." },
  { key: "visited", label: "Visited", description: "Cells you have already been on: safe ice." },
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
  const prefix = uniquePrefix("lg");
  const svg = el("svg", { viewBox: "-3 -3 106 106", class: "legend-swatch", "aria-hidden": "true",
    focusable: "false" });
  svg.appendChild(defs(prefix));
  const g = el("g");
  g.appendChild(key === "goal" ? drawGoal() : drawIce());
  if (key === "hole") g.appendChild(drawHole());
  if (key === "start") g.appendChild(drawStart());
  if (key === "fog") g.appendChild(drawFog(prefix));
  if (key === "slippery" || key === "checkedSlippery") g.appendChild(drawCrack());
  if (key === "checkedSlippery") g.appendChild(drawCheckedSlippery());
  if (key === "checkedSafe") g.appendChild(drawCheckedSafe());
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
