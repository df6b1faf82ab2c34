"""What each agent may know, as plain immutable views built from the world state.

Human models, robot policies and the participant's browser all receive one of these, never the
``GridMap``: the hidden slippery cells cannot leak through a view.

The human's legal actions leave out the sensor checks that could tell them nothing: a check of a
hole, the start or the goal (the public map shows what they are) or of a cell whose truth they
already know (walked on, fallen into or checked before). What counts as known is the human's own
board, never the truth, so a refused check reveals nothing hidden.
"""

from __future__ import annotations

from dataclasses import dataclass

from backend.domain.actions import HumanAction, HumanResponse, RobotAction, classify_response
from backend.domain.grid import Direction, Layout
from backend.domain.rules import Game, RoundParams, WorldState


@dataclass(frozen=True)
class HumanView:
    """The human's side of the board before it acts."""

    layout: Layout
    params: RoundParams
    pos: int
    believed_slippery: int  # the human's own (possibly wrong) knowledge
    revealed: int  # cells whose truth is known (visited, fallen into, detected)
    visited: int
    steps_used: int
    falls: int
    detections: int
    sensor_left: int | None
    legal_actions: tuple[HumanAction, ...]
    last_human: HumanAction | None
    last_robot: RobotAction  # effective robot answer on the previous turn
    last_robot_direction: Direction | None
    last_fell: bool

    @property
    def steps_left(self) -> int:
        return self.params.max_steps - self.steps_used

    @property
    def was_intervened(self) -> bool:
        return self.last_robot.intervenes

    @property
    def known_slippery(self) -> int:
        """Ice the human knows for sure is slippery (the sensor showed it, or they fell in)."""
        return self.revealed & self.believed_slippery & ~self.layout.holes

    @property
    def checked_safe(self) -> int:
        """Ice the sensor showed safe and the team has not walked on (walking on a cell is the
        other way its safety becomes known; falls reveal only slippery cells)."""
        return self.revealed & ~self.believed_slippery & ~self.layout.holes & ~self.visited


@dataclass(frozen=True)
class RobotView:
    """The robot's side of the board after the human proposed ``human_action``."""

    layout: Layout
    params: RoundParams
    state: WorldState  # positions, counts and which cells were seen: no hidden truth in it
    human_action: HumanAction
    believed_slippery: int  # the robot's own (possibly wrong) knowledge
    response: HumanResponse  # how the proposal relates to the robot's last intervention
    robot_direction: Direction  # where the robot would move if it took control
    # False when the rules carry out any answer as no-assist (a detection, or the turn right
    # after an interruption or a detection under the paper's intervention rules)
    can_intervene: bool = True

    @property
    def pos(self) -> int:
        return self.state.pos

    @property
    def blocked(self) -> int:
        """Cells the robot avoids when it plans: holes and cells it believes slippery."""
        return self.layout.holes | self.believed_slippery


# why the sensor could tell the human nothing about a cell, as a code and in words
SENSOR_KNOWN = {
    "hole": "it is a hole",
    "start": "it is the start",
    "goal": "it is the goal",
    "visited": "you have already been on it",
    "known": "you already know whether it is slippery",
}


def sensor_known_reason(layout: Layout, revealed: int, visited: int, cell: int) -> str | None:
    """Why a sensor check of ``cell`` could tell the human nothing (a ``SENSOR_KNOWN`` code),
    or None when it can tell them something. Decided from the public layout and the cells
    whose truth the human already knows: never from whether the cell is really slippery."""
    if cell < 0:
        return None  # off the map: the rules refuse that, not this check
    if layout.holes >> cell & 1:
        return "hole"
    if cell == layout.start:
        return "start"
    if cell == layout.goal:
        return "goal"
    if visited >> cell & 1:
        return "visited"
    if revealed >> cell & 1:
        return "known"
    return None


def informative_actions(game: Game, s: WorldState) -> tuple[HumanAction, ...]:
    """The legal human actions without the sensor checks that could tell the human nothing."""
    step = game.layout.step_table[s.pos]
    return tuple(a for a in game.legal_human_actions(s) if not a.is_detect
                 or sensor_known_reason(game.layout, s.revealed, s.visited,
                                        step[a.direction]) is None)


def human_view(game: Game, s: WorldState) -> HumanView:
    return HumanView(
        layout=game.layout,
        params=game.params,
        pos=s.pos,
        believed_slippery=game.human_believed(s),
        revealed=s.revealed,
        visited=s.visited,
        steps_used=s.steps,
        falls=s.falls,
        detections=s.detections,
        sensor_left=game.sensor_left(s),
        legal_actions=informative_actions(game, s),
        last_human=HumanAction(s.prev_human) if s.prev_human >= 0 else None,
        last_robot=RobotAction(s.prev_robot),
        last_robot_direction=Direction(s.prev_robot_dir) if s.prev_robot_dir >= 0 else None,
        last_fell=s.prev_fell,
    )


def robot_view(game: Game, s: WorldState, human_action: HumanAction) -> RobotView:
    return RobotView(
        layout=game.layout,
        params=game.params,
        state=s,
        human_action=human_action,
        believed_slippery=game.robot_believed(s),
        response=classify_response(s.prev_robot, s.prev_human, s.prev_robot_dir,
                                   int(human_action)),
        robot_direction=game.robot_direction(s),
        can_intervene=not human_action.is_detect and game.can_intervene(s),
    )
