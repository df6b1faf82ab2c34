"""A resolved turn with everything a log, a replay or the participant's screen needs."""

from __future__ import annotations

from dataclasses import dataclass

from backend.domain.actions import (
    HumanAction,
    HumanResponse,
    InterventionKind,
    RobotAction,
    classify_response,
)
from backend.domain.explanations import (
    OwnMove,
    Reason,
    RobotMessage,
    intervention_reason,
    own_move_note,
    robot_message,
)
from backend.domain.grid import Direction
from backend.domain.rules import Game, RewardParts, WorldState


@dataclass(frozen=True)
class TurnOutcome:
    human_action: HumanAction
    response: HumanResponse  # the proposal judged against the previous intervention
    robot_action: RobotAction  # what the robot chose
    effective_robot_action: RobotAction  # after the rules' normalisations
    robot_direction: Direction | None  # the robot's move under take-control
    pos_before: int
    pos_after: int
    target: int  # cell entered, fallen into or detected; -1 when interrupted
    fell: bool
    detected_slippery: bool | None  # the sensor's reading, None when no detection
    reached_goal: bool
    reward: RewardParts
    newly_revealed: int  # bitmasks of what this turn taught each agent
    human_newly_seen: int
    robot_newly_seen: int
    message: RobotMessage
    before: WorldState
    after: WorldState

    @property
    def step_cost(self) -> int:
        return self.after.steps - self.before.steps


def resolve_turn(game: Game, s: WorldState, human: int, robot: int) -> TurnOutcome:
    """Validate and apply one turn; raises IllegalActionError for an illegal human action."""
    action = game.check_human_action(s, human)
    requested = RobotAction(robot)
    after, _ = game.step(s, int(action), int(requested))
    # the stepped state records the robot's answer after the rules' normalisations
    effective = RobotAction(after.prev_robot)
    direction = Direction(after.prev_robot_dir) if after.prev_robot_dir >= 0 else None
    # reason and message follow the effective answer: an intervention the rules overrode
    # (a detection, or right after an interruption or a detection) reads as a plain move
    reason: Reason | None = None
    own_move: OwnMove | None = None
    if effective.intervenes:
        believed = game.robot_believed(s)
        reason = intervention_reason(game.layout, game.oracle, believed, s.pos, action)
        if direction is not None:
            # cracks the participant's board shows where nothing is known yet
            shown_cracked = game.human_believed(s) & ~s.revealed
            own_move = own_move_note(game.layout, game.oracle, believed, s.pos, direction,
                                     shown_cracked)
    if action.is_detect:
        target = game.layout.step_table[s.pos][action.direction]
    elif effective.kind is InterventionKind.INTERRUPT:
        target = -1
    else:
        moved = direction if direction is not None else action.direction
        target = game.layout.step_table[s.pos][moved]
    return TurnOutcome(
        human_action=action,
        response=classify_response(s.prev_robot, s.prev_human, s.prev_robot_dir, int(action)),
        robot_action=requested,
        effective_robot_action=effective,
        robot_direction=direction,
        pos_before=s.pos,
        pos_after=after.pos,
        target=target,
        fell=after.prev_fell,
        detected_slippery=game.grid.is_slippery(target) if action.is_detect else None,
        reached_goal=after.reached_goal,
        reward=game.reward_parts(s, after),
        newly_revealed=after.revealed & ~s.revealed,
        human_newly_seen=after.human_seen & ~s.human_seen,
        robot_newly_seen=after.robot_seen & ~s.robot_seen,
        message=robot_message(action, effective, direction, reason, own_move),
        before=s,
        after=after,
    )
