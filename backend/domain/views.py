"""What each agent may know, as plain immutable views built from the world state.

Human models, robot policies and the participant's browser all receive one of these, never the
``GridMap``: the hidden slippery cells cannot leak through a view.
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
        legal_actions=game.legal_human_actions(s),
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
