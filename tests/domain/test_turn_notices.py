"""The title and outcome sentences of a turn's message, word for word as the participant
reads them (the browser shows them unchanged)."""

from __future__ import annotations

import pytest

from backend.domain import Direction, HumanAction, InterventionKind
from backend.domain.explanations import Fall, TurnNotice, turn_notice

MOVE, DETECT = HumanAction.move(Direction.UP), HumanAction.detect(Direction.LEFT)
NONE, INTERRUPT, TAKE = (InterventionKind.NONE, InterventionKind.INTERRUPT,
                         InterventionKind.TAKE_CONTROL)

FALL_TITLE = "A fall: back to the start"
HOLE = "The robot fell into a hole."
SLIPPED = "The ice was slippery: the robot slipped into the water."
# after a take-control the fall was the robot's own move: the sentence names the ice it moved
# onto (not the cell its explanation may have called slippery), in the explanation's words
# when that said the move was a risk
ROBOT_SLIPPED = "The ice the robot moved onto was slippery: it slipped into the water."
ROBOT_RISKED = "The ice the robot risked was slippery: it slipped into the water."
GOAL = "You reached the goal!"
NO_STEPS = "No steps are left: the round is over."


def notice(action: HumanAction = MOVE, kind: InterventionKind = NONE, *,
           fall: Fall | None = None, sensed: bool | None = None, goal: bool = False,
           over: bool = False, risked: bool = False) -> TurnNotice:
    return turn_notice(action, kind, fall=fall, detected_slippery=sensed, reached_goal=goal,
                       round_over=over or goal, risked=risked)


@pytest.mark.parametrize(("got", "title", "outcome"), [
    # a fall on a plain move: the fall is the title, so the sentence does not repeat it
    (notice(fall=Fall.HOLE), FALL_TITLE, HOLE),
    (notice(fall=Fall.SLIPPERY), FALL_TITLE, SLIPPED),
    # a fall under the robot's own title says that the team starts over
    (notice(kind=TAKE, fall=Fall.SLIPPERY), "The robot took control",
     f"{ROBOT_SLIPPED} Back to the start."),
    (notice(kind=TAKE, fall=Fall.SLIPPERY, risked=True), "The robot took control",
     f"{ROBOT_RISKED} Back to the start."),
    # "risked" belongs to the robot's own move only
    (notice(fall=Fall.SLIPPERY, risked=True), FALL_TITLE, SLIPPED),
    (notice(kind=TAKE, fall=Fall.HOLE), "The robot took control", f"{HOLE} Back to the start."),
    (notice(kind=INTERRUPT, fall=Fall.SLIPPERY), "The robot stopped your move",
     f"{SLIPPED} Back to the start."),
    # the sensor
    (notice(DETECT, sensed=False), "Sensor result", "The sensor shows: that cell is safe."),
    (notice(DETECT, sensed=True), "Sensor result", "The sensor shows: that cell is slippery."),
    # the goal: the title of a plain move, a sentence after an intervention
    (notice(goal=True), GOAL, None),
    (notice(kind=TAKE, goal=True), "The robot took control", GOAL),
    # out of steps, alone or after what else happened
    (notice(over=True), None, NO_STEPS),
    (notice(kind=INTERRUPT, over=True), "The robot stopped your move", NO_STEPS),
    (notice(DETECT, sensed=True, over=True), "Sensor result",
     f"The sensor shows: that cell is slippery. {NO_STEPS}"),
    (notice(fall=Fall.HOLE, over=True), FALL_TITLE, f"{HOLE} {NO_STEPS}"),
    (notice(kind=TAKE, fall=Fall.SLIPPERY, over=True), "The robot took control",
     f"{ROBOT_SLIPPED} Back to the start. {NO_STEPS}"),
    # nothing to add
    (notice(), None, None),
    (notice(kind=INTERRUPT), "The robot stopped your move", None),
    (notice(kind=TAKE), "The robot took control", None),
])
def test_each_turn_reads_word_for_word(got: TurnNotice, title: str | None,
                                          outcome: str | None) -> None:
    assert got == TurnNotice(title=title, outcome=outcome)
