// One turn with the server: propose (with the round's next sequence number), play the reply,
// settle. A stale or repeated proposal resyncs from the server's board, an illegal one says
// so, and a lost connection leaves everything as it was (the same sequence number is used
// again, so nothing can be applied twice). Input is paused from the proposal until the
// reply has been shown; after the robot took control it stays paused a moment longer, with
// the new position marked, so a move planned from the old cell is not made from the new one.

import { api, goToCurrentStep, showNotice } from "/static/js/net.js";
import { state, isLegal, playing, sensorRefusal, sleep } from "/static/js/game-state.js";
import {
  draw, renderHud, setBusy, setHint, startThinking, stopThinking, pausedFeedback,
  readyAfterPoke, MOVED_HINT,
} from "/static/js/game-view.js";
import { showMessage, announce } from "/static/js/robot-message.js";
import { playReply } from "/static/js/turn-animation.js";
import { showSummary } from "/static/js/round-end.js";
import { rowCol } from "/static/js/board.js";

const MOVED_PAUSE_MS = 1200; // how long input waits after the robot moved the team

export async function propose(kind, direction) {
  if (!playing()) return;
  if (state.busy) {
    pausedFeedback();
    return;
  }
  if (!isLegal(kind, direction)) {
    if (kind === "move") setHint("You cannot move that way: it leaves the lake.");
    else setHint(sensorRefusal(direction));
    return;
  }
  const rt = Math.max(0, Math.round(performance.now() - state.readyAt));
  const before = state.board;
  const body = { seq: before.next_seq, action: kind, direction, client_rt_ms: rt };
  state.detect = false;
  state.highlight = null;
  state.poked = false;
  setHint("");
  setBusy(true, "thinking");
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
    setBusy(true, "animating");
    const robotMoved = await playReply(before, reply.data);
    if (robotMoved && playing()) await robotMovedPause();
    settle();
    readyAfterPoke(robotMoved);
    return;
  }
  await handleError(reply);
}

/** The robot moved the team: mark the new cell, say so, and wait a moment before the next
 * move is accepted. The hint and the mark stay until the next proposal. */
async function robotMovedPause() {
  const b = state.board;
  setBusy(true, "moved");
  const marks = [].concat(state.highlight || []).filter((m) => m && m.kind !== "moved");
  state.highlight = [...marks, { cell: b.position, kind: "moved" }];
  setHint(MOVED_HINT, "moved");
  draw({ flash: true });
  const [r, c] = rowCol(b, b.position);
  announce(`${MOVED_HINT} You are now in row ${r + 1}, column ${c + 1}.`, false, { keepOther: true });
  await sleep(MOVED_PAUSE_MS);
}

/** After a turn (or on arrival): ready for the next proposal, or the round's summary. */
export function settle() {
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

async function handleError(reply) {
  const error = reply.data && reply.data.error;
  if (reply.status === 409 && (error === "stale_sequence" || error === "round_over")) {
    // another tab or an earlier copy of this request moved the round on: take the server's
    // board as it is, without repeating anything
    await resync();
    return;
  }
  if (reply.status === 422 && (error === "illegal_action" || error === "sensor_target_known")) {
    const legal = reply.data.detail && reply.data.detail.legal_actions;
    if (Array.isArray(legal)) state.board = { ...state.board, legal_actions: legal };
    setHint(error === "sensor_target_known" ? reply.data.message
      : "That is not possible right now. Please choose another move.");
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
