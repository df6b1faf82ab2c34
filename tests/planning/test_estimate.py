"""The leaf value of the team model (``rollout="estimate"``, the default): the pending move
answered by a steering robot, then the robot's walk to the goal in the state's world."""

from __future__ import annotations

import random

import pytest

from backend.domain import Game, HumanAction, RobotAction, RoundParams
from backend.planning.team_model import HumanSimConfig, TeamModel, TeamState
from tests.gridmaker import make_grid

GAMMA = 0.99
COUNTS = (1, 1) * 4


def model(epsilon: float = 0.0, sign: float = 1.0, max_steps: int = 80) -> TeamModel:
    game = Game(make_grid(["BFFF", "FFFF", "FFFF", "FFFG"]), RoundParams(max_steps=max_steps))
    return TeamModel(game, HumanSimConfig(epsilon=epsilon), sign=sign, rollout="estimate")


def walk(n: int, kappa: float = 30.0) -> float:
    return -(1 - GAMMA**n) / (1 - GAMMA) + GAMMA**n * kappa


def test_walk_value_without_a_pending_action() -> None:
    m = model()
    state = TeamState(m.game.initial_state(), -1, COUNTS)
    assert m.rollout(state, random.Random(0), 0, 30, GAMMA) == pytest.approx(walk(6))


def test_pending_action_is_carried_out_first() -> None:
    m = model()
    start = m.game.initial_state()
    toward = TeamState(start, int(HumanAction.MOVE_RIGHT), COUNTS)
    value = m.rollout(toward, random.Random(0), 0, 30, GAMMA)
    assert value == pytest.approx(-1 + GAMMA * walk(5))
    # a move that ends on the goal is worth its reward alone
    near = start._replace(pos=14)
    at_goal = TeamState(near, int(HumanAction.MOVE_RIGHT), COUNTS)
    assert m.rollout(at_goal, random.Random(0), 0, 30, GAMMA) == pytest.approx(29.0)


def test_a_move_off_the_robots_path_is_answered_by_taking_control() -> None:
    m = model()
    start = m.game.initial_state()
    # the robot's first step is RIGHT (Direction order breaks the tie with DOWN); LEFT is off
    # the grid, so UP is illegal: take the 3-move detour cell instead, from (1, 1)
    inner = start._replace(pos=5)
    assert m.game.robot_direction(inner) != HumanAction.MOVE_UP
    away = TeamState(inner, int(HumanAction.MOVE_UP), COUNTS)
    # the steering robot takes control: one move closer (3 left), not the human's move away
    assert m.rollout(away, random.Random(0), 0, 30, GAMMA) == pytest.approx(-1 + GAMMA * walk(3))
    # right after an interruption the rules let the move through: it is walked from (0, 1)
    stopped = inner._replace(prev_robot=int(RobotAction.INTERRUPT), prev_human=0)
    through = TeamState(stopped, int(HumanAction.MOVE_UP), COUNTS)
    assert m.rollout(through, random.Random(0), 0, 30, GAMMA) == pytest.approx(-1 + GAMMA * walk(5))


def test_the_walk_falls_where_the_world_is_slippery_and_reroutes_on_what_it_reads() -> None:
    # a 1-wide detour: the direct way along the top row passes (0, 2)
    terrain = ["BFSFG", "FFFFF"]
    unseen = Game(make_grid(terrain, robot_errors=[(0, 2)]))  # the robot reads it as safe
    m = TeamModel(unseen, HumanSimConfig(epsilon=0.0), rollout="estimate")
    state = TeamState(unseen.initial_state(), -1, COUNTS)
    # walk right, fall into (0, 2) after 2 moves, restart; then 5 moves around below
    n = 2 + 6
    fallen = -(1 - GAMMA**n) / (1 - GAMMA) - 10.0 + GAMMA**n * 30.0
    assert m.rollout(state, random.Random(0), 0, 30, GAMMA) == pytest.approx(fallen)
    # read correctly from (0, 1), the cell is avoided: 6 moves, no fall
    seen = Game(make_grid(terrain))
    m2 = TeamModel(seen, HumanSimConfig(epsilon=0.0), rollout="estimate")
    value = m2.rollout(TeamState(seen.initial_state(), -1, COUNTS), random.Random(0), 0, 30,
                       GAMMA)
    assert value == pytest.approx(walk(6))


def test_the_walk_is_valued_to_the_end_of_the_round() -> None:
    # the leaf ignores the search horizon: 28 levels deep it still sees the goal
    fast = model()
    deep = fast.rollout(TeamState(fast.game.initial_state(), -1, COUNTS), random.Random(0),
                        28, 30, GAMMA)
    assert deep == pytest.approx(walk(6))
    # but not beyond the round's step budget: 4 steps left, no goal bonus
    tight = model(max_steps=4)
    value = tight.rollout(TeamState(tight.game.initial_state(), -1, COUNTS), random.Random(0),
                          0, 30, GAMMA)
    assert value == pytest.approx(-(1 - GAMMA**4) / (1 - GAMMA))


def test_adversarial_estimate_is_negated() -> None:
    state_args = (-1, COUNTS)
    good, bad = model(), model(sign=-1.0)
    s = good.game.initial_state()
    assert bad.rollout(TeamState(s, *state_args), random.Random(0), 0, 30, GAMMA) == \
        pytest.approx(-good.rollout(TeamState(s, *state_args), random.Random(0), 0, 30, GAMMA))


def test_unknown_rollout_is_refused() -> None:
    with pytest.raises(ValueError, match="rollout must be one of"):
        TeamModel(model().game, rollout="clever")


def test_the_steering_robot_overrules_only_moves_that_bring_the_goal_no_closer() -> None:
    from backend.planning.team_model import off_robot_path

    game = Game(make_grid(["BFFF", "FHFF", "FFFF", "FFFG"]))
    start = game.initial_state()
    right, down = int(HumanAction.MOVE_RIGHT), int(HumanAction.MOVE_DOWN)
    # from the start both right and down are shortest: neither is overruled
    assert not off_robot_path(game, start, right) and not off_robot_path(game, start, down)
    at = start._replace(pos=1)  # (0, 1): down enters the hole, left walks away
    assert off_robot_path(game, at, down)
    assert off_robot_path(game, at, int(HumanAction.MOVE_LEFT))
    assert not off_robot_path(game, at, right)
    # a sensor check, or the turn after an interruption, is never overruled
    assert not off_robot_path(game, at, int(HumanAction.DETECT_DOWN))
    stopped = at._replace(prev_robot=int(RobotAction.INTERRUPT), prev_human=down)
    assert not off_robot_path(game, stopped, down)


def test_the_imagined_human_never_complies_into_a_hole() -> None:
    # B F F : the robot stops a move right from the start; the only other move (down) is a
    # H F F   hole, so even a human who always complies goes on with the stopped move
    # F F G
    model = TeamModel(Game(make_grid(["BFF", "HFF", "FFG"])), HumanSimConfig(epsilon=0.3))
    world, _ = model.game.step(model.game.initial_state(), int(HumanAction.MOVE_RIGHT),
                               int(RobotAction.INTERRUPT))
    complying = (1000, 1) * 4  # compliance counts: almost surely complies
    rng = random.Random(2)
    actions = {model.sample_human(world, complying, rng)[0] for _ in range(200)}
    assert actions == {int(HumanAction.MOVE_RIGHT)}
    literal = TeamModel(model.game, HumanSimConfig(epsilon=0.3, safe_random_moves=False))
    assert int(HumanAction.MOVE_DOWN) in {literal.sample_human(world, complying, rng)[0]
                                          for _ in range(200)}


def test_the_imagined_human_does_not_comply_into_a_cell_it_fell_into() -> None:
    model = TeamModel(Game(make_grid(["BFF", "SFF", "FFG"])), HumanSimConfig(epsilon=0.3))
    fell, _ = model.game.step(model.game.initial_state(), int(HumanAction.MOVE_DOWN),
                              int(RobotAction.NO_ASSIST))
    assert fell.falls == 1 and fell.pos == 0
    world, _ = model.game.step(fell, int(HumanAction.MOVE_RIGHT), int(RobotAction.INTERRUPT))
    rng = random.Random(3)
    actions = {model.sample_human(world, (1000, 1) * 4, rng)[0] for _ in range(200)}
    assert actions == {int(HumanAction.MOVE_RIGHT)}
