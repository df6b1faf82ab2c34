// Playing a reply on the board: the avatar's move, the robot's stop (a nudge towards the
// refused cell), a fall (into the cell, a splash, then back at the start), a sensor reading;
// and the message that goes with it. The HUD (steps, score, falls) changes together with the
// message, not after the animation.

import { neighbour, avatarBody } from "/static/js/board.js";
import { state, ui, sleep, reducedMotion } from "/static/js/game-state.js";
import { draw, renderHud } from "/static/js/game-view.js";
import { showMessage, turnMessage } from "/static/js/robot-message.js";

const MOVE_MS = 300; // keep in step with the avatar transition in board.css

/** Show the reply's message and play its turn; the board ends as the reply's board.
 * Resolves to true when the robot moved the team (it took control). */
export async function playReply(before, reply) {
  const { turn, board: after } = reply;
  const [kind, direction] = (turn.human_action || "").split("_");
  const action = turn.robot_action;
  const animate = !reducedMotion();
  showMessage(turnMessage(turn));
  renderHud(after);

  if (kind === "detect") {
    state.board = after;
    const target = neighbour(after, turn.pos_before, direction);
    state.highlight = { cell: target, kind: turn.detected_slippery ? "sensor-slippery" : "sensor-safe" };
    draw({ flash: true });
  } else if (action === "interrupt" || action === "interrupt_explain") {
    const target = neighbour(before, turn.pos_before, direction);
    state.board = after;
    state.highlight = { cell: target, kind: "stop" };
    draw({ flash: true });
    if (animate) await nudge(direction);
    return false;
  } else {
    const takeover = action === "take_control" || action === "take_control_explain";
    const moved = takeover && turn.robot_direction ? turn.robot_direction : direction;
    const proposedCell = takeover ? neighbour(before, turn.pos_before, direction) : -1;
    const proposed = proposedCell >= 0 ? { cell: proposedCell, kind: "proposed" } : null;
    if (turn.fell) {
      // into the hole or onto the slippery cell, then back to the start
      const fellAt = neighbour(before, turn.pos_before, moved);
      draw({ board: before, avatarCell: fellAt, animate, highlight: proposed });
      if (animate) {
        await sleep(MOVE_MS);
        draw({ board: before, avatarCell: fellAt, highlight: [proposed, { cell: fellAt, kind: "fall" }] });
        await fallEffect();
      }
      state.board = after;
      state.highlight = proposed;
      draw({ animate: false });
      if (animate) await appearEffect();
    } else {
      state.board = after;
      state.highlight = proposed;
      draw({ animate });
      if (animate) await sleep(MOVE_MS + 40);
    }
    return takeover;
  }
  return false;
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
