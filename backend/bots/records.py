"""What a bot keeps of each finished round and of each turn reply in it.

Only fields of the participant-facing replies are kept: a bot knows what a participant's
browser knows, so the summary's figures are ones a participant could have computed.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class TurnRecord:
    human_action: str  # the proposal, e.g. "move_right" or "detect_up"
    robot_action: str  # the effective answer (an intervention the rules void is "no_assist")
    pos_before: int
    intervened: bool
    fell: bool
    reached_goal: bool
    # whether a safe fallback answered because the robot was late; None when the reply does
    # not say (the participant API does not carry it today)
    fallback: bool | None = None

    @classmethod
    def from_reply(cls, turn: Mapping[str, Any]) -> TurnRecord:
        """The ``turn`` object of a ``POST /api/v1/rounds/{id}/actions`` reply."""
        flag = turn.get("fallback")
        return cls(human_action=str(turn["human_action"]),
                   robot_action=str(turn["robot_action"]), pos_before=int(turn["pos_before"]),
                   intervened=bool(turn["intervened"]), fell=bool(turn["fell"]),
                   reached_goal=bool(turn["reached_goal"]),
                   # the server may store a reason string; any non-empty value means "yes"
                   fallback=None if "fallback" not in turn else bool(flag))


@dataclass(frozen=True)
class RoundRecord:
    kind: str  # demo | practice | main
    condition_label: str
    score: float
    steps_used: int
    falls: int
    detections: int
    reached_goal: bool
    moves: int
    # every turn reply the bot received, in order (a resync after a lost reply skips one)
    turns: tuple[TurnRecord, ...] = ()
