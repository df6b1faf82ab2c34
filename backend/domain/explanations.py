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


# --- what the participant reads about the turn's result ----------------------------------------
class Fall(StrEnum):
    """What the team fell into: a hole (on the public map) or the slippery cell it stepped
    on (which the participant sees from then on). Nothing about any other cell."""

    HOLE = "hole"
    SLIPPERY = "slippery"


@dataclass(frozen=True)
class TurnNotice:
    """The message's head line and its outcome sentences, shown as they are; ``None`` when
    there is nothing to say."""

    title: str | None
    outcome: str | None


_TITLE = {
    InterventionKind.INTERRUPT: "The robot stopped your move",
    InterventionKind.TAKE_CONTROL: "The robot took control",
}
_SENSOR_TITLE = "Sensor result"
_FALL_TITLE = "A fall: back to the start"


def fall_notice(fall: Fall, *, back_to_start: bool) -> str:
    """The fall, and (when the title does not already say so) that the team starts over."""
    what = ("The robot fell into a hole." if fall is Fall.HOLE
            else "The ice was slippery: the robot slipped into the water.")
    return f"{what} Back to the start." if back_to_start else what


def detection_notice(slippery: bool) -> str:
    return f"The sensor shows: that cell is {'slippery' if slippery else 'safe'}."


def goal_notice() -> str:
    return "You reached the goal!"


def out_of_steps_notice() -> str:
    return "No steps are left: the round is over."


def turn_notice(
    action: HumanAction,
    kind: InterventionKind,
    *,
    fall: Fall | None,
    detected_slippery: bool | None,
    reached_goal: bool,
    round_over: bool,
) -> TurnNotice:
    """The title and outcome of one turn's message. ``kind`` is the robot's effective answer;
    a turn with no title of its own takes the fall's or the goal's as its title."""
    title: str | None
    outcomes: list[str] = []
    if action.is_detect:
        title = _SENSOR_TITLE
        if detected_slippery is not None:
            outcomes.append(detection_notice(detected_slippery))
    else:
        title = _TITLE.get(kind)
    if fall is not None:
        fall_is_title = title is None
        if fall_is_title:
            title = _FALL_TITLE
        outcomes.insert(0, fall_notice(fall, back_to_start=not fall_is_title))
    if reached_goal:
        if title is None:
            title = goal_notice()
        else:
            outcomes.append(goal_notice())
    elif round_over:
        outcomes.append(out_of_steps_notice())
    return TurnNotice(title=title, outcome=" ".join(outcomes) or None)
