"""The turn reply's wording on a real turn: the fall names the cell fallen into (a hole on
the public map, or the slippery cell the participant sees from then on), the sensor its
reading, and the last turn the end of the round."""

from __future__ import annotations

from backend.domain import Direction, Game, HumanAction, RobotAction, RoundParams, resolve_turn
from backend.domain.rules import WorldState
from backend.study.participation.game import turn_wording
from tests.gridmaker import make_grid

UP, RIGHT, DOWN, LEFT = (HumanAction.move(d) for d in Direction)
NA = RobotAction.NO_ASSIST

#  B F F F
#  F H S F
#  F F F F
#  S F H G
TERRAIN = ["BFFF", "FHSF", "FFFF", "SFHG"]


def last_wording(game: Game, *moves: HumanAction) -> dict[str, str | None]:
    state: WorldState = game.initial_state()
    wording: dict[str, str | None] = {}
    for move in moves:
        outcome = resolve_turn(game, state, int(move), int(NA))
        wording, state = turn_wording(outcome, game.layout), outcome.after
    return wording


def test_a_fall_into_a_hole_and_a_slip_on_slippery_ice_read_differently() -> None:
    game = Game(make_grid(TERRAIN))
    assert last_wording(game, RIGHT, DOWN) == {
        "title": "A fall: back to the start", "outcome": "The robot fell into a hole."}
    assert last_wording(game, RIGHT, RIGHT, DOWN) == {
        "title": "A fall: back to the start",
        "outcome": "The ice was slippery: the robot slipped into the water."}


def test_the_sensor_goal_and_last_step_are_worded() -> None:
    game = Game(make_grid(TERRAIN))
    assert last_wording(game, RIGHT, RIGHT, HumanAction.detect(Direction.DOWN)) == {
        "title": "Sensor result", "outcome": "The sensor shows: that cell is slippery."}
    assert last_wording(game, RIGHT, HumanAction.detect(Direction.RIGHT)) == {
        "title": "Sensor result", "outcome": "The sensor shows: that cell is safe."}
    assert last_wording(game, RIGHT, RIGHT, RIGHT, DOWN, DOWN, DOWN) == {
        "title": "You reached the goal!", "outcome": None}
    assert last_wording(game, RIGHT) == {"title": None, "outcome": None}
    short = Game(make_grid(TERRAIN), RoundParams(max_steps=2))
    assert last_wording(short, RIGHT, RIGHT) == {
        "title": None, "outcome": "No steps are left: the round is over."}
