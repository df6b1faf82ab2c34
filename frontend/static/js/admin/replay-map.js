// The replay page's map panel: the round's map drawn twice with the game's renderer, as the
// participant saw it before the first move and as stored (true slippery cells and the robot's
// own map overlaid). Data: the "map" part of <script id="replay-data">.

import { renderBoard } from "/static/js/board.js";

const map = JSON.parse(document.getElementById("replay-data").textContent).map;
if (map) {
  renderBoard(document.getElementById("replay-map-seen"), map.as_seen, {});
  renderBoard(document.getElementById("replay-map-stored"), map.as_seen, {
    trueSlippery: map.true_slippery,
    robotBelieved: map.robot_believed,
  });
}
