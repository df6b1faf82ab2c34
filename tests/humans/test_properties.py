"""Properties over random play: legality and determinism of every model."""

from __future__ import annotations

import random

from hypothesis import given, settings
from hypothesis import strategies as st

from backend.domain import Game, GridMap, HumanAction, RobotAction, RoundParams, human_view
from backend.humans import BetaSpec, DynamicHuman, DynamicRules, HumanModel, StaticHuman
from tests.humans.helpers import lake, pond

GRIDS = (lake(), pond())
RULES = (DynamicRules.dislikes_take_control(), DynamicRules.likes_explanations(),
         DynamicRules.outcome_driven(), DynamicRules(random_reset_prob=0.4, success_gain=1))

unit = st.floats(0.0, 1.0)
betas = st.builds(BetaSpec, st.floats(0.5, 90.0), st.floats(0.5, 90.0))


@st.composite
def models(draw: st.DrawFn) -> tuple[HumanModel, GridMap]:
    grid = draw(st.sampled_from(GRIDS))
    psi, share, spont = draw(unit), draw(unit), draw(unit)
    oracle = grid if draw(st.booleans()) else None
    moves = draw(st.sampled_from(("safe", "any")))
    if draw(st.booleans()):
        compliance = draw(st.one_of(betas, unit))
        return StaticHuman(psi, compliance, explanation_bonus=draw(st.floats(-1, 1)),
                           detect_share=share, spontaneous_detect=spont,
                           oracle_map=oracle, random_moves=moves), grid
    return DynamicHuman(psi, draw(betas), draw(st.sampled_from(RULES)), detect_share=share,
                        spontaneous_detect=spont, oracle_map=oracle,
                        random_moves=moves), grid


def run(model: HumanModel, g: Game, seed: int) -> list[tuple[int, int]]:
    """Play a round against a random robot; check legality at every turn."""
    rng, robot_rng = random.Random(seed), random.Random(seed + 1)
    s = g.initial_state()
    trace = []
    while not s.done:
        view = human_view(g, s)
        action = model.act(view, rng)
        assert isinstance(action, HumanAction)
        assert action in view.legal_actions
        robot = robot_rng.choice(list(RobotAction))
        trace.append((int(action), int(robot)))
        s, _ = g.step(s, int(action), int(robot))
    return trace


@settings(max_examples=150, deadline=None)
@given(models(), st.integers(0, 2**32), st.sampled_from([None, 0, 1, 3]),
       st.integers(1, 40))
def test_always_returns_a_legal_action(
    model_grid: tuple[HumanModel, GridMap], seed: int, sensor: int | None, max_steps: int
) -> None:
    model, grid = model_grid
    run(model, Game(grid, RoundParams(max_steps=max_steps, sensor_limit=sensor)), seed)


@settings(max_examples=40, deadline=None)
@given(models(), st.integers(0, 2**32))
def test_same_seed_same_round(model_grid: tuple[HumanModel, GridMap], seed: int) -> None:
    model, grid = model_grid
    g = Game(grid, RoundParams(max_steps=40, sensor_limit=3))
    first = run(model, g, seed)
    model.reset()
    assert run(model, g, seed) == first


def test_different_seeds_differ() -> None:
    g = Game(pond(), RoundParams(max_steps=40))
    human = StaticHuman(0.5, BetaSpec(50, 50))
    traces = {tuple(run(human, g, seed)) for seed in range(10)}
    assert len(traces) > 5


def test_models_use_no_global_randomness() -> None:
    g = Game(pond(), RoundParams(max_steps=40))
    human = DynamicHuman(0.7, BetaSpec(50, 50), DynamicRules.outcome_driven())
    random.seed(1)
    first = run(human, g, 5)
    human.reset()
    random.seed(2)
    assert run(human, g, 5) == first
