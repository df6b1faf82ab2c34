"""Rule-by-rule tests of the Frozen-Lake transition on small hand-made maps."""

from __future__ import annotations

import pytest

from backend.domain import (
    Direction,
    Game,
    HumanAction,
    HumanResponse,
    IllegalActionError,
    RobotAction,
    RoundParams,
    classify_response,
    resolve_turn,
)
from backend.domain.errors import DomainError, MapError
from backend.domain.grid import GridMap
from tests.gridmaker import make_grid

UP, RIGHT, DOWN, LEFT = (HumanAction.move(d) for d in Direction)
D_RIGHT, D_DOWN = HumanAction.DETECT_RIGHT, HumanAction.DETECT_DOWN
NA, INT, TC = RobotAction.NO_ASSIST, RobotAction.INTERRUPT, RobotAction.TAKE_CONTROL

#  B F F F
#  F H S F
#  F F F F
#  S F H G
TERRAIN = ["BFFF", "FHSF", "FFFF", "SFHG"]


def cell(r: int, c: int) -> int:
    return r * 4 + c


@pytest.fixture
def game() -> Game:
    return Game(make_grid(TERRAIN))


def play(game: Game, *turns: tuple[int, int]):  # type: ignore[no-untyped-def]
    return play_from(game, game.initial_state(), *turns)


def test_initial_state_observes_neighbours_of_start(game: Game) -> None:
    s = game.initial_state()
    assert s.pos == 0 and s.steps == 0
    assert s.human_seen == s.robot_seen == (1 << cell(0, 1)) | (1 << cell(1, 0))
    assert s.revealed == 1 and s.visited == 1


def test_move_costs_one_step_and_reveals_cell(game: Game) -> None:
    s, (out,) = play(game, (RIGHT, NA))
    assert s.pos == cell(0, 1) and s.steps == 1
    assert out.reward.total == -1.0 and out.step_cost == 1
    assert s.revealed >> cell(0, 1) & 1
    # the new neighbours (including the hole below) are now seen by both agents
    assert s.human_seen >> cell(1, 1) & 1 and s.robot_seen >> cell(0, 2) & 1


def test_fall_into_slippery_returns_to_start_and_reveals(game: Game) -> None:
    s, outs = play(game, (RIGHT, NA), (RIGHT, NA), (DOWN, NA))
    assert outs[-1].fell and outs[-1].target == cell(1, 2)
    assert s.pos == 0 and s.falls == 1 and s.steps == 3
    assert s.revealed >> cell(1, 2) & 1
    assert game.human_believed(s) >> cell(1, 2) & 1
    assert outs[-1].reward.fall == -10.0 and outs[-1].reward.total == -11.0
    assert not s.done  # the round goes on


def test_fall_into_hole(game: Game) -> None:
    s, outs = play(game, (DOWN, NA), (RIGHT, NA))
    assert outs[-1].fell and s.pos == 0 and s.falls == 1


def test_interrupt_keeps_team_in_place_and_costs_a_step(game: Game) -> None:
    s, (out,) = play(game, (RIGHT, INT))
    assert s.pos == 0 and s.steps == 1 and out.target == -1
    assert not out.fell and out.reward.total == -1.0
    custom = Game(make_grid(TERRAIN), RoundParams(interruption_steps=0))
    s2, _ = play(custom, (RIGHT, INT))
    assert s2.steps == 0


def test_take_control_moves_along_robots_shortest_path() -> None:
    # The robot believes (1,2) slippery only once seen; from (0,2) its path goes right.
    game = Game(make_grid(TERRAIN))
    s, _ = play(game, (RIGHT, NA), (RIGHT, NA))
    assert s.pos == cell(0, 2)
    direction = game.robot_direction(s)
    assert direction == Direction.RIGHT  # (1,2) is slippery and seen, so not DOWN
    s2, (out,) = play_from(game, s, (DOWN, TC))
    assert out.effective_robot_action == TC and out.robot_direction == Direction.RIGHT
    assert s2.pos == cell(0, 3) and not out.fell and out.step_cost == 1


def play_from(game: Game, state, *turns):  # type: ignore[no-untyped-def]
    outs = []
    for human, robot in turns:
        out = resolve_turn(game, state, human, robot)
        outs.append(out)
        state = out.after
    return state, outs


def test_take_control_with_same_move_is_no_assist(game: Game) -> None:
    s = game.initial_state()
    direction = game.robot_direction(s)
    out = resolve_turn(game, s, HumanAction.move(direction), TC)
    assert out.effective_robot_action == NA and out.robot_direction is None


def test_robot_never_intervenes_on_a_detection(game: Game) -> None:
    out = resolve_turn(game, game.initial_state(), D_RIGHT, RobotAction.INTERRUPT_EXPLAIN)
    assert out.effective_robot_action == NA


def test_detection_costs_steps_and_rho_and_reveals_truth() -> None:
    game = Game(make_grid(TERRAIN, human_errors=[(1, 2)]))  # human misses (1,2)
    s, outs = play(game, (RIGHT, NA), (D_DOWN, NA))
    out = outs[-1]
    assert out.detected_slippery is False  # (1,1) is a hole, not slippery
    s, outs = play(game, (RIGHT, NA), (RIGHT, NA))
    assert not game.human_believed(s) >> cell(1, 2) & 1  # false negative
    s, (det,) = play_from(game, s, (D_DOWN, NA))
    assert det.detected_slippery is True and det.target == cell(1, 2)
    assert det.step_cost == 2 and det.reward.detection == -2.0 and det.reward.total == -4.0
    assert game.human_believed(s) >> cell(1, 2) & 1  # corrected by the sensor
    assert game.robot_believed(s) >> cell(1, 2) & 1  # revealed to both
    assert s.pos == cell(0, 2)  # detection does not move


def test_sensor_limit_and_step_budget_are_enforced() -> None:
    game = Game(make_grid(TERRAIN), RoundParams(sensor_limit=1))
    s, _ = play(game, (D_RIGHT, NA))
    assert game.sensor_left(s) == 0
    assert all(not a.is_detect for a in game.legal_human_actions(s))
    with pytest.raises(IllegalActionError, match="no sensor uses"):
        resolve_turn(game, s, D_RIGHT, NA)
    tight = Game(make_grid(TERRAIN), RoundParams(max_steps=3))
    s, _ = play(tight, (RIGHT, NA), (LEFT, NA))
    assert not tight.can_detect(s)
    with pytest.raises(IllegalActionError, match="not enough steps"):
        resolve_turn(tight, s, D_RIGHT, NA)


def test_unlimited_sensor() -> None:
    game = Game(make_grid(TERRAIN), RoundParams(sensor_limit=None))
    s, _ = play(game, *[(D_RIGHT, NA)] * 10)
    assert s.detections == 10 and game.sensor_left(s) is None


def test_moves_off_the_map_are_illegal(game: Game) -> None:
    s = game.initial_state()
    assert UP not in game.legal_human_actions(s) and LEFT not in game.legal_human_actions(s)
    with pytest.raises(IllegalActionError, match="leaves the map"):
        resolve_turn(game, s, UP, NA)
    with pytest.raises(IllegalActionError, match="unknown action"):
        resolve_turn(game, s, 42, NA)


def test_perception_errors_false_negative_and_false_positive() -> None:
    grid = make_grid(TERRAIN, human_errors=[(0, 1)], robot_errors=[(1, 0)])
    game = Game(grid)
    s = game.initial_state()
    # human sees the safe (0,1) as slippery (false positive); robot sees safe (1,0) slippery
    assert game.human_believed(s) == 1 << cell(0, 1)
    assert game.robot_believed(s) == 1 << cell(1, 0)
    # stepping on a false-positive cell reveals it is safe
    s2, _ = play_from(game, s, (RIGHT, NA))
    assert not game.human_believed(s2) >> cell(0, 1) & 1


def test_fog_is_part_of_the_public_layout_and_does_not_change_rules() -> None:
    fogged = make_grid(TERRAIN, fog=["NNNN", "NFFN", "NFFN", "NNNN"])
    clear = make_grid(TERRAIN)
    assert fogged.layout.fog == sum(1 << c for c in (5, 6, 9, 10))
    turns = [(RIGHT, NA), (RIGHT, NA), (DOWN, NA)]
    s1, _ = play(Game(fogged), *turns)
    s2, _ = play(Game(clear), *turns)
    assert s1 == s2


def test_goal_ends_round_with_bonus() -> None:
    game = Game(make_grid(["BF", "FG"]))
    s, outs = play(game, (RIGHT, NA), (DOWN, NA))
    assert s.done and s.reached_goal and outs[-1].reward.goal == 30.0
    assert game.score(s) == 80 - 2 + 30
    assert game.legal_human_actions(s) == ()
    with pytest.raises(IllegalActionError, match="over"):
        resolve_turn(game, s, UP, NA)


def test_round_ends_at_max_steps() -> None:
    game = Game(make_grid(TERRAIN), RoundParams(max_steps=4))
    s, _ = play(game, (RIGHT, NA), (LEFT, NA), (RIGHT, INT), (RIGHT, NA))
    assert s.done and not s.reached_goal and s.steps == 4
    assert game.score(s) == 0.0


def test_hand_computed_round_matches_equation_3() -> None:
    params = RoundParams(max_steps=80, alpha=10, rho=2, kappa=30)
    game = Game(make_grid(TERRAIN), params)
    turns = [
        (RIGHT, NA), (RIGHT, NA), (DOWN, NA),  # fall into (1,2): 3 steps, 1 fall
        # the interruption comes before the detection: right after one it would not take effect
        (DOWN, INT),  # interruption: 1 step
        (D_RIGHT, NA),  # detection: 2 steps, rho
        (DOWN, NA), (DOWN, NA), (RIGHT, NA), (RIGHT, NA),  # to (2,2)
        (RIGHT, NA), (DOWN, NA),  # (2,3) then goal
    ]
    s, outs = play(game, *turns)
    assert s.reached_goal
    steps = 3 + 2 + 1 + 6
    expected = 80 - steps - 10 * 1 - 2 * 1 + 30
    assert game.score(s) == expected
    assert params.max_steps + sum(o.reward.total for o in outs) == expected


def test_response_classification() -> None:
    # after an interrupt: repeating opposes, detecting is its own category, else complies
    assert classify_response(INT, RIGHT, -1, RIGHT) is HumanResponse.OPPOSED
    assert classify_response(INT, RIGHT, -1, DOWN) is HumanResponse.COMPLIED
    assert classify_response(INT, RIGHT, -1, D_RIGHT) is HumanResponse.DETECTED
    # after a take-control that moved DOWN: moving back UP opposes
    assert classify_response(TC, RIGHT, Direction.DOWN, UP) is HumanResponse.OPPOSED
    assert classify_response(TC, RIGHT, Direction.DOWN, RIGHT) is HumanResponse.COMPLIED
    assert classify_response(NA, RIGHT, -1, RIGHT) is HumanResponse.NO_INTERVENTION


def test_outcome_records_response_to_previous_intervention(game: Game) -> None:
    _, outs = play(game, (RIGHT, INT), (RIGHT, NA))
    assert outs[0].response is HumanResponse.NO_INTERVENTION
    assert outs[1].response is HumanResponse.OPPOSED


def test_explanations_only_in_explain_styles(game: Game) -> None:
    s, _ = play(game, (DOWN, NA))  # at (1,0); right of it is the hole (1,1)
    plain = resolve_turn(game, s, RIGHT, INT)
    told = resolve_turn(game, s, RIGHT, RobotAction.INTERRUPT_EXPLAIN)
    assert plain.message.explanation is None and "stopped" in plain.message.text
    assert told.message.explanation is not None and "hole" in told.message.explanation
    tc = resolve_turn(game, s, RIGHT, RobotAction.TAKE_CONTROL_EXPLAIN)
    assert "took control" in tc.message.text and tc.message.explanation is not None


def test_explanation_names_the_believed_slippery_cell(game: Game) -> None:
    s, _ = play(game, (RIGHT, NA), (RIGHT, NA))
    out = resolve_turn(game, s, DOWN, RobotAction.INTERRUPT_EXPLAIN)
    assert out.message.explanation == "I think the cell below you is slippery."


def test_invalid_params_and_maps_are_refused() -> None:
    with pytest.raises(DomainError):
        RoundParams(max_steps=0)
    with pytest.raises(DomainError):
        RoundParams(alpha=-1)
    with pytest.raises(DomainError):
        RoundParams(sensor_limit=-2)
    with pytest.raises(MapError, match="both a hole and slippery"):
        GridMap.build(name="x", n_rows=2, n_cols=2, start=0, goal=3, holes=2, slippery=2)
    with pytest.raises(MapError, match="error cells"):
        GridMap.build(name="x", n_rows=2, n_cols=2, start=0, goal=3, holes=2, slippery=0,
                      human_errors=2)
    with pytest.raises(MapError, match="outside"):
        GridMap.build(name="x", n_rows=2, n_cols=2, start=0, goal=3, holes=0, slippery=1 << 9)
