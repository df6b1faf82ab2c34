"""The turn reply's wording on a real turn: the fall names the cell fallen into (a hole on
the public map, or the slippery cell the participant sees from then on), the sensor its
reading, and the last turn the end of the round. A fall on the robot's own take-control move
names the ice the robot moved onto, in its explanation's words when that called it a risk."""

from __future__ import annotations

from backend.domain import Direction, Game, HumanAction, RobotAction, RoundParams, resolve_turn
from backend.domain.rules import WorldState
from backend.study.participation.game import turn_wording
from tests.domain.seeded_turns import cut_off_turns, seeded_turns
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


# --- a fall on the robot's own take-control move ------------------------------------------
ROBOT_SLIPPED = ("The ice the robot moved onto was slippery: it slipped into the water. "
                 "Back to the start.")
ROBOT_RISKED = ("The ice the robot risked was slippery: it slipped into the water. "
                "Back to the start.")

#  F B S      the robot misreads the slippery cell below the start as safe
#  F S F
#  F F G
MISREAD = ["FBS", "FSF", "FFG"]


def test_a_robot_that_calls_your_cell_slippery_and_slips_on_its_own_says_whose_ice_it_was(
) -> None:
    game = Game(make_grid(MISREAD, robot_errors=[(1, 1)]))
    state = game.initial_state()
    outcome = resolve_turn(game, state, int(RIGHT), int(RobotAction.TAKE_CONTROL_EXPLAIN))
    assert outcome.robot_direction is Direction.DOWN and outcome.fell
    # the participant sees the cracks below; the robot says it thinks that move safe
    assert outcome.message.explanation == (
        "I think the cell to your right is slippery. I think moving down is safe.")
    # not "The ice was slippery", which reads as if the robot had been right about that cell
    assert turn_wording(outcome, game.layout) == {"title": "The robot took control",
                                                  "outcome": ROBOT_SLIPPED}


# the only ways to the goal cross slippery ice: the robot believes the goal cut off
CUT_OFF = ["BSSF", "FHHF", "FHHF", "FHHG", "SFFF"]


def test_a_fall_on_ice_the_robot_said_it_would_risk_reads_as_that_risk() -> None:
    game = Game(make_grid(CUT_OFF))
    full = (1 << game.layout.size) - 1
    walked = 1 | 1 << 4 | 1 << 8 | 1 << 12
    state = game.initial_state()._replace(pos=12, robot_seen=full, human_seen=full,
                                          revealed=walked, visited=walked)
    told = resolve_turn(game, state, int(UP), int(RobotAction.TAKE_CONTROL_EXPLAIN))
    assert told.fell and told.message.said_risky
    assert turn_wording(told, game.layout)["outcome"] == ROBOT_RISKED
    # without an explanation nothing was said about a risk
    silent = resolve_turn(game, state, int(UP), int(RobotAction.TAKE_CONTROL))
    assert silent.fell and not silent.message.said_risky
    assert turn_wording(silent, game.layout)["outcome"] == ROBOT_SLIPPED


def test_every_take_control_fall_on_the_shipped_maps_names_the_robots_ice() -> None:
    falls = [t for t in (*seeded_turns(), *cut_off_turns())
             if t.outcome.fell and t.outcome.robot_direction is not None]
    risked = 0
    for turn in falls:
        out = turn.outcome
        assert not turn.game.layout.holes >> out.target & 1  # never into a hole
        wording = turn_wording(out, turn.game.layout)
        assert wording["title"] == "The robot took control"
        expected = ROBOT_RISKED if out.message.said_risky else ROBOT_SLIPPED
        assert wording["outcome"] is not None and wording["outcome"].startswith(expected)
        risked += out.message.said_risky
    assert len(falls) > 50 and risked > 10
