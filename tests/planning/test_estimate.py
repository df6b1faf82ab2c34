"""The closed-form leaf value (``rollout="estimate"``) of the team model."""

from __future__ import annotations

import random

import pytest

from backend.domain import Game, HumanAction, RoundParams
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


def test_random_moves_slow_the_walk_and_the_horizon_cuts_the_bonus() -> None:
    slow = model(epsilon=0.5)
    state = TeamState(slow.game.initial_state(), -1, COUNTS)
    assert slow.rollout(state, random.Random(0), 0, 30, GAMMA) == pytest.approx(walk(12))
    # only 3 levels of search left: no goal bonus, three steps of cost
    fast = model()
    short = fast.rollout(TeamState(fast.game.initial_state(), -1, COUNTS), random.Random(0),
                         28, 30, GAMMA)
    assert short == pytest.approx(-(1 - GAMMA**3) / (1 - GAMMA))
    # nor beyond the round's step budget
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
