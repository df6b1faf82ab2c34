// The robot's message box and the screen-reader announcements. Every sentence of a turn's
// message comes from the server (turn.title, turn.message, turn.explanation, turn.outcome);
// this module only chooses how it looks: the tone, the icon and whether it interrupts a
// screen reader.

import { ui } from "/static/js/game-state.js";

const ICONS = {
  stop: '<svg viewBox="0 0 100 100"><polygon points="61,22 78,39 78,61 61,78 39,78 22,61 22,39 39,22" fill="#d55e00" stroke="#fff" stroke-width="4"/><rect x="33" y="45" width="34" height="10" rx="3" fill="#fff"/></svg>',
  robot: '<svg viewBox="0 0 100 100"><line x1="50" y1="24" x2="50" y2="12" stroke="#063a5c" stroke-width="5" stroke-linecap="round"/><circle cx="50" cy="10" r="6" fill="#f0e442" stroke="#063a5c" stroke-width="3"/><rect x="20" y="24" width="60" height="44" rx="12" fill="#0072b2" stroke="#063a5c" stroke-width="4"/><circle cx="38" cy="44" r="8" fill="#fff"/><circle cx="62" cy="44" r="8" fill="#fff"/><rect x="30" y="72" width="40" height="16" rx="6" fill="#0b4f7a"/></svg>',
  fall: '<svg viewBox="0 0 100 100"><ellipse cx="50" cy="56" rx="38" ry="30" fill="#17232e" stroke="#5d7285" stroke-width="5"/><path d="M26 52 q6 -7 12 0 t12 0 t12 0 t12 0 M32 67 q6 -7 12 0 t12 0 t12 0" stroke="#56b4e9" stroke-width="5" fill="none" stroke-linecap="round"/></svg>',
  sensor: '<svg viewBox="0 0 100 100"><circle cx="50" cy="50" r="30" fill="none" stroke="#cc79a7" stroke-width="7" stroke-dasharray="12 8"/><path d="M50 6 V22 M50 78 V94 M6 50 H22 M78 50 H94" stroke="#cc79a7" stroke-width="7" stroke-linecap="round"/><circle cx="50" cy="50" r="8" fill="#cc79a7"/></svg>',
  goal: '<svg viewBox="0 0 100 100"><line x1="32" y1="90" x2="32" y2="10" stroke="#2b2f33" stroke-width="7" stroke-linecap="round"/><path d="M35 12 L84 28 L35 46 Z" fill="#009e73" stroke="#00573f" stroke-width="3" stroke-linejoin="round"/></svg>',
};

/**
 * Show a message: {action, tone, icon, title, text, explanation, outcome, assertive}.
 * The box keeps its size (reserved in CSS), so nothing around it moves.
 */
export function showMessage(message) {
  ui.message.dataset.robotAction = message.action || "";
  ui.message.dataset.tone = message.tone || "neutral";
  ui.messageIcon.innerHTML = ICONS[message.icon] || "";
  ui.messageTitle.textContent = message.title || "";
  ui.messageHead.hidden = !message.title;
  ui.messageText.textContent = message.text || "";
  ui.explanation.textContent = message.explanation ? message.explanation : "";
  ui.explanation.hidden = !message.explanation;
  ui.outcome.textContent = message.outcome || "";
  ui.outcome.hidden = !message.outcome;
  ui.message.classList.remove("is-new");
  void ui.message.offsetWidth; // restart the entrance animation
  ui.message.classList.add("is-new");
  const spoken = [message.title, message.text, message.explanation && `Reason: ${message.explanation}`,
    message.outcome].filter(Boolean).join(" ");
  announce(spoken, message.assertive);
}

/** Say `textToSay` to screen readers; options.keepOther: leave the other region alone (a
 * polite note must not cut off the robot's assertive message). */
export function announce(textToSay, assertive, options = {}) {
  const region = assertive ? ui.assertiveRegion : ui.politeRegion;
  const other = assertive ? ui.politeRegion : ui.assertiveRegion;
  if (!options.keepOther) other.textContent = "";
  region.textContent = "";
  // a fresh text node a moment later, so the same sentence twice is still announced
  setTimeout(() => { region.textContent = textToSay; }, 60);
}

/** The message for one turn: the server's words, with the tone and icon that suit them. */
export function turnMessage(turn) {
  const [kind] = (turn.human_action || "").split("_");
  const action = turn.robot_action;
  const message = {
    action, title: turn.title, text: turn.message, explanation: turn.explanation || null,
    outcome: turn.outcome,
  };
  if (kind === "detect") {
    message.tone = "sensor";
    message.icon = "sensor";
  } else if (action === "interrupt" || action === "interrupt_explain") {
    message.tone = "interrupt";
    message.icon = "stop";
    message.assertive = true;
  } else if (action === "take_control" || action === "take_control_explain") {
    message.tone = "control";
    message.icon = "robot";
    message.assertive = true;
  } else {
    message.tone = "neutral";
  }
  if (turn.fell) {
    if (message.tone === "neutral") { // the fall is the title
      message.tone = "fall";
      message.icon = "fall";
    }
    message.assertive = true;
  }
  if (turn.reached_goal && message.tone === "neutral") { // the goal is the title
    message.tone = "goal";
    message.icon = "goal";
  }
  return message;
}
