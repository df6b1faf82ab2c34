"""What the robot tells the participant: the wording of every robot response.

An explanation gives the reason, on the robot's own knowledge, against the human's proposed move
(a hole, a cell the robot believes slippery, a shorter way on its map, or simply another move).
A take-control explanation may add a sentence about the robot's own move, so that the text
never contradicts the move made: when the robot sees no safe way to the goal it says so (and
says when its move takes the team onto ice it believes slippery), and when the participant's
board shows cracks on the cell it moves onto it says it thinks that move safe. The server and
the browser show these texts unchanged, so wording lives here only.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

from backend.domain.actions import HumanAction, InterventionKind, RobotAction
from backend.domain.grid import Direction, Layout
from backend.domain.paths import UNREACHABLE, DistanceOracle


class Reason(StrEnum):
    """Why the human's proposed move is a bad idea, by the robot's knowledge."""

    HOLE = "hole"
    SLIPPERY = "slippery"
    LONGER_PATH = "longer_path"  # only when the robot's map has a strictly shorter safe way
    OTHER = "other"


class OwnMove(StrEnum):
    """What a take-control explanation adds about the robot's own move."""

    # the robot sees no safe way to the goal and its move enters a cell it believes slippery
    CROSSING = "crossing"
    # the robot sees no safe way to the goal; this move is onto ice it believes safe
    NO_SAFE_WAY = "no_safe_way"
    # the participant's board shows cracks on the cell the robot moves onto, which the robot
    # believes safe
    THINKS_SAFE = "thinks_safe"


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

_NO_SAFE_WAY = "I can't see a safe way to the goal, so I'm taking the least risky way I can see"
_OWN_MOVE = {
    OwnMove.CROSSING: _NO_SAFE_WAY + (", even though moving {dir} takes us onto ice I think"
                                      " is slippery."),
    OwnMove.NO_SAFE_WAY: _NO_SAFE_WAY + ".",
    OwnMove.THINKS_SAFE: "I think moving {dir} is safe.",
}
# with no safe way to the goal, "a shorter way" would be untrue and "another move is better"
# says less than the sentence about the robot's own way
_SAID_BY_OWN_MOVE = {Reason.LONGER_PATH, Reason.OTHER}


@dataclass(frozen=True)
class RobotMessage:
    """What the participant is told after a turn. ``explanation`` is None when the condition
    gives no explanation (or the robot did not intervene); ``own_move`` is what a take-control
    explanation says about the robot's own move (None: nothing)."""

    kind: InterventionKind
    text: str
    reason: Reason | None = None
    explanation: str | None = None
    own_move: OwnMove | None = None

    @property
    def said_risky(self) -> bool:
        """Whether the participant was told the robot's move goes onto ice it thinks slippery."""
        return self.explanation is not None and self.own_move is OwnMove.CROSSING


def intervention_reason(
    layout: Layout,
    oracle: DistanceOracle,
    robot_believed: int,
    pos: int,
    action: HumanAction,
) -> Reason:
    """Why, by the robot's own knowledge, the proposed move is a bad idea. "A shorter way"
    only when the robot's map (holes and the cells it believes slippery avoided) has a way
    from here that is strictly shorter than any through the proposed cell."""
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
    if dist[pos] < UNREACHABLE and dist[target] >= dist[pos]:
        return Reason.LONGER_PATH
    return Reason.OTHER


def own_move_note(
    layout: Layout,
    oracle: DistanceOracle,
    robot_believed: int,
    pos: int,
    direction: Direction,
    shown_cracked: int,
) -> OwnMove | None:
    """What a take-control explanation says about the robot's move ``direction`` from ``pos``.
    ``shown_cracked`` are the cells the participant's board shows as looking slippery (their
    own perception, not yet known either way)."""
    target = layout.step_table[pos][direction]
    if target < 0:
        return None
    if robot_believed >> target & 1:
        return OwnMove.CROSSING
    if oracle.distances(layout.holes | robot_believed)[pos] >= UNREACHABLE:
        return OwnMove.NO_SAFE_WAY
    if shown_cracked >> target & 1:
        return OwnMove.THINKS_SAFE
    return None


def robot_message(
    action: HumanAction,
    effective: RobotAction,
    robot_direction: Direction | None,
    reason: Reason | None,
    own_move: OwnMove | None = None,
) -> RobotMessage:
    """The message for one robot response (before any fall or goal notice is added).
    ``own_move`` is used only for a take-control."""
    kind = effective.kind
    if kind is InterventionKind.NONE:
        return RobotMessage(kind=kind, text=_plain(action))
    if kind is not InterventionKind.TAKE_CONTROL or robot_direction is None:
        own_move = None
    explanation = None
    if effective.explains and (reason is not None or own_move is not None):
        explanation = _explanation(action, reason, robot_direction, own_move)
    if kind is InterventionKind.INTERRUPT:
        text = (f"The robot stopped your move {action.direction.label}. "
                "You stay where you are: choose your next action.")
    else:
        moved = robot_direction.label if robot_direction is not None else "elsewhere"
        text = f"The robot took control and moved {moved} instead of {action.direction.label}."
    return RobotMessage(kind=kind, text=text, reason=reason, explanation=explanation,
                        own_move=own_move)


def _explanation(action: HumanAction, reason: Reason | None,
                 robot_direction: Direction | None, own_move: OwnMove | None) -> str:
    parts: list[str] = []
    cut_off = own_move in (OwnMove.CROSSING, OwnMove.NO_SAFE_WAY)
    if reason is not None and not (cut_off and reason in _SAID_BY_OWN_MOVE):
        parts.append(_EXPLANATION[reason].format(dir=action.direction.label,
                                                 where=_WHERE[action.direction]))
    if own_move is not None and robot_direction is not None:
        parts.append(_OWN_MOVE[own_move].format(dir=robot_direction.label))
    return " ".join(parts)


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


def fall_notice(fall: Fall, *, back_to_start: bool, robot_moved: bool = False,
                risked: bool = False) -> str:
    """The fall, and (when the title does not already say so) that the team starts over.
    ``robot_moved``: the robot's own take-control move fell, so the sentence names the ice
    the robot moved onto (not the cell an explanation may have called slippery); ``risked``:
    its explanation said that move goes onto ice it thinks slippery."""
    if fall is Fall.HOLE:
        what = "The robot fell into a hole."
    elif risked:
        what = "The ice the robot risked was slippery: it slipped into the water."
    elif robot_moved:
        what = "The ice the robot moved onto was slippery: it slipped into the water."
    else:
        what = "The ice was slippery: the robot slipped into the water."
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
    risked: bool = False,
) -> TurnNotice:
    """The title and outcome of one turn's message. ``kind`` is the robot's effective answer;
    a turn with no title of its own takes the fall's or the goal's as its title. ``risked``:
    the explanation said the robot's take-control move goes onto ice it thinks slippery
    (``RobotMessage.said_risky``)."""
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
        robot_moved = kind is InterventionKind.TAKE_CONTROL and not action.is_detect
        outcomes.insert(0, fall_notice(fall, back_to_start=not fall_is_title,
                                       robot_moved=robot_moved, risked=risked and robot_moved))
    if reached_goal:
        if title is None:
            title = goal_notice()
        else:
            outcomes.append(goal_notice())
    elif round_over:
        outcomes.append(out_of_steps_notice())
    return TurnNotice(title=title, outcome=" ".join(outcomes) or None)
