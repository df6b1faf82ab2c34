"""What the robot tells the participant: the wording of every robot response.

Explanations give one reason, derived from the robot's own knowledge and the human's proposed
move. The server and the browser show these texts unchanged, so wording lives here only.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

from backend.domain.actions import HumanAction, InterventionKind, RobotAction
from backend.domain.grid import Direction, Layout
from backend.domain.paths import UNREACHABLE, DistanceOracle


class Reason(StrEnum):
    HOLE = "hole"
    SLIPPERY = "slippery"
    LONGER_PATH = "longer_path"
    OTHER = "other"


_WHERE = {
    Direction.UP: "the cell above you",
    Direction.RIGHT: "the cell to your right",
    Direction.DOWN: "the cell below you",
    Direction.LEFT: "the cell to your left",
}

_EXPLANATION = {
    Reason.HOLE: "Moving {dir} would take us into a hole.",
    Reason.SLIPPERY: "I think {where} is slippery.",
    Reason.LONGER_PATH: "I know a shorter way to the goal than moving {dir}.",
    Reason.OTHER: "I think another move is better for the team here.",
}


@dataclass(frozen=True)
class RobotMessage:
    """What the participant is told after a turn. ``explanation`` is None when the condition
    gives no explanation (or the robot did not intervene)."""

    kind: InterventionKind
    text: str
    reason: Reason | None = None
    explanation: str | None = None


def intervention_reason(
    layout: Layout,
    oracle: DistanceOracle,
    robot_believed: int,
    pos: int,
    action: HumanAction,
) -> Reason:
    """Why, by the robot's own knowledge, the proposed move is a bad idea."""
    if action.is_detect:
        return Reason.OTHER
    target = layout.step_table[pos][action.direction]
    if target < 0:
        return Reason.OTHER
    if layout.holes >> target & 1:
        return Reason.HOLE
    if robot_believed >> target & 1:
        return Reason.SLIPPERY
    dist = oracle.distances(layout.holes | robot_believed)
    if dist[target] >= UNREACHABLE or dist[target] >= dist[pos]:
        return Reason.LONGER_PATH
    return Reason.OTHER


def robot_message(
    action: HumanAction,
    effective: RobotAction,
    robot_direction: Direction | None,
    reason: Reason | None,
) -> RobotMessage:
    """The message for one robot response (before any fall or goal notice is added)."""
    kind = effective.kind
    if kind is InterventionKind.NONE:
        return RobotMessage(kind=kind, text=_plain(action))
    explanation = None
    if effective.explains and reason is not None:
        explanation = _EXPLANATION[reason].format(
            dir=action.direction.label, where=_WHERE[action.direction]
        )
    if kind is InterventionKind.INTERRUPT:
        text = (f"The robot stopped your move {action.direction.label}. "
                "You stay where you are: choose your next action.")
    else:
        moved = robot_direction.label if robot_direction is not None else "elsewhere"
        text = f"The robot took control and moved {moved} instead of {action.direction.label}."
    return RobotMessage(kind=kind, text=text, reason=reason, explanation=explanation)


def _plain(action: HumanAction) -> str:
    if action.is_detect:
        return f"You used the sensor on {_WHERE[action.direction]}."
    return f"You moved {action.direction.label}."


def fall_notice() -> str:
    return "The robot slipped into the water. The team goes back to the start."


def detection_notice(direction: Direction, slippery: bool) -> str:
    verdict = "slippery" if slippery else "safe"
    return f"The sensor shows that {_WHERE[direction]} is {verdict}."


def goal_notice() -> str:
    return "You reached the goal!"


def out_of_steps_notice() -> str:
    return "No steps are left: the round is over."
