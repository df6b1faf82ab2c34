// The game page: shows the participant's board, sends each proposal to the server and shows
// what the robot did. The server is the only source of truth: the page starts from the board
// rendered into page-data and replaces it with the board of every reply, so a reload restores
// everything and nothing is kept in the browser.
//
// This module starts the page; the rest is in
//   game-state.js      the page's state, its elements and questions about the board
//   game-view.js       drawing the board, the HUD, the controls and the hint
//   robot-message.js   the robot's message box (the server's words) and announcements
//   turn-protocol.js   propose -> reply -> settle, resync and errors
//   turn-animation.js  playing a reply on the board (moves, stops, falls, sensor readings)
//   round-end.js       the end-of-round summary and Continue
//   game-input.js      keys and buttons

// Page events (shown, reload, focus lost/gained) are logged for every page by events.js.
import { renderLegend, legendItems } from "/static/js/board.js";
import { state, ui, playing } from "/static/js/game-state.js";
import { draw, renderHud } from "/static/js/game-view.js";
import { showMessage } from "/static/js/robot-message.js";
import { settle } from "/static/js/turn-protocol.js";
import { continueOn } from "/static/js/round-end.js";
import { toggleDetect, onKeyDown, onMoveClick } from "/static/js/game-input.js";

function start() {
  renderLegend(ui.legend, legendItems());
  for (const button of ui.moveButtons) button.addEventListener("click", onMoveClick);
  // while input is paused the toggle is aria-disabled: toggleDetect says why it did nothing
  ui.sensorToggle.addEventListener("click", () => toggleDetect());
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
