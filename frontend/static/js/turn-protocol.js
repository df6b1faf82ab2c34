// One turn with the server: propose (with the round's next sequence number), play the reply,
// settle. A stale or repeated proposal resyncs from the server's board, an illegal one says
// so, and a lost connection leaves everything as it was (the same sequence number is used
// again, so nothing can be applied twice).

import { api, goToCurrentStep, showNotice } from "/static/js/net.js";
import { state, isLegal, playing } from "/static/js/game-state.js";
import {
  draw, renderHud, setBusy, setHint, startThinking, stopThinking,
} from "/static/js/game-view.js";
import { showMessage } from "/static/js/robot-message.js";
import { playReply } from "/static/js/turn-animation.js";
import { showSummary } from "/static/js/round-end.js";

export async function propose(kind, direction) {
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
    settle();
    return;
  }
  await handleError(reply);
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
