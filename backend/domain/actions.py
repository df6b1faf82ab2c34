"""Integer-coded actions of both agents and the human's response to an intervention.

Integer codes keep the planner's tree keys and the logged steps compact; the enums give them
readable names. Human actions 0-3 move, 4-7 use the detection sensor, in Direction order.
"""

from __future__ import annotations

from enum import IntEnum

from backend.domain.grid import Direction


class HumanAction(IntEnum):
    MOVE_UP = 0
    MOVE_RIGHT = 1
    MOVE_DOWN = 2
    MOVE_LEFT = 3
    DETECT_UP = 4
    DETECT_RIGHT = 5
    DETECT_DOWN = 6
    DETECT_LEFT = 7

    @property
    def is_detect(self) -> bool:
        return self >= 4

    @property
    def direction(self) -> Direction:
        return Direction(self & 3)

    @classmethod
    def move(cls, direction: Direction) -> HumanAction:
        return cls(int(direction))

    @classmethod
    def detect(cls, direction: Direction) -> HumanAction:
        return cls(4 + int(direction))

    @property
    def label(self) -> str:
        verb = "detect" if self.is_detect else "move"
        return f"{verb} {self.direction.label}"


class InterventionKind(IntEnum):
    NONE = 0
    INTERRUPT = 1
    TAKE_CONTROL = 2


class RobotAction(IntEnum):
    """The robot's answer to a proposed human action (the paper's action space)."""

    NO_ASSIST = 0
    INTERRUPT = 1
    TAKE_CONTROL = 2
    INTERRUPT_EXPLAIN = 3
    TAKE_CONTROL_EXPLAIN = 4

    @property
    def kind(self) -> InterventionKind:
        return _KIND[self]

    @property
    def explains(self) -> bool:
        return self >= 3

    @property
    def intervenes(self) -> bool:
        return self != RobotAction.NO_ASSIST

    @classmethod
    def of(cls, kind: InterventionKind, *, explain: bool) -> RobotAction:
        if kind is InterventionKind.NONE:
            return cls.NO_ASSIST
        base = 1 if kind is InterventionKind.INTERRUPT else 2
        return cls(base + 2 if explain else base)


_KIND = (
    InterventionKind.NONE,
    InterventionKind.INTERRUPT,
    InterventionKind.TAKE_CONTROL,
    InterventionKind.INTERRUPT,
    InterventionKind.TAKE_CONTROL,
)


class HumanResponse(IntEnum):
    """How a human action relates to the robot's intervention on the turn before.

    After an interruption, repeating the stopped move opposes it; after a take-control, moving
    straight back (undoing the robot's move) opposes it. Using the sensor instead is its own
    category; both OPPOSED and DETECTED count as non-compliance for the robot's belief.
    """

    NO_INTERVENTION = 0
    COMPLIED = 1
    OPPOSED = 2
    DETECTED = 3

    @property
    def complied(self) -> bool:
        return self is HumanResponse.COMPLIED


def classify_response(
    previous_robot: int, previous_human: int, robot_direction: int, action: int
) -> HumanResponse:
    """Classify ``action`` given the previous turn's effective robot action, the human action it
    answered and the direction the robot moved (for take-control; -1 otherwise)."""
    if previous_robot == RobotAction.NO_ASSIST or previous_human < 0:
        return HumanResponse.NO_INTERVENTION
    if action >= 4:
        return HumanResponse.DETECTED
    if _KIND[previous_robot] is InterventionKind.INTERRUPT:
        return HumanResponse.OPPOSED if action == previous_human else HumanResponse.COMPLIED
    opposed = robot_direction >= 0 and action == (robot_direction + 2) % 4
    return HumanResponse.OPPOSED if opposed else HumanResponse.COMPLIED
