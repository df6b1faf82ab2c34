"""Issue 27: the map prior's view patterns and the imagined human's choice sets."""

from __future__ import annotations

import random
from collections import Counter

import pytest

from backend.domain.paths import DistanceOracle
from backend.domain.rules import Game, RoundParams
from backend.map_library import load_maps
from backend.planning.team_model import HumanSimConfig, TeamModel
from backend.planning.worlds import (
    PAPER_VIEWS_CUT_OFF,
    MapPrior,
    RobotKnowledge,
    WorldSampler,
    derive_prior,
    view_pattern,
)

STUDY_MAPS = [f"MAP{i}" for i in range(1, 14)]


def test_the_shipped_pattern_frequencies_are_the_paper_maps_own() -> None:
    library = load_maps()
    fitted = derive_prior([library[name] for name in STUDY_MAPS])
    assert fitted.views_cut_off == pytest.approx(PAPER_VIEWS_CUT_OFF)


def _pattern_shares(prior: MapPrior, names: list[str], draws: int) -> list[float]:
    library = load_maps()
    counts: Counter[int] = Counter()
    nothing = RobotKnowledge(seen=0, revealed=0, believed_slippery=0)
    for name in names:
        layout = library[name].layout
        oracle = DistanceOracle(layout)
        sampler = WorldSampler(layout, prior, oracle)
        rng = random.Random(7)
        counts.update(view_pattern(oracle, sampler.sample(nothing, rng)) for _ in range(draws))
    total = sum(counts.values())
    return [counts[p] / total for p in range(4)]


def test_the_tilted_prior_draws_the_maps_view_patterns_and_the_independent_one_does_not() -> None:
    names = ["MAP2", "MAP6", "MAP9", "MAP13"]
    tilted = _pattern_shares(MapPrior(views_cut_off=PAPER_VIEWS_CUT_OFF), names, 250)
    plain = _pattern_shares(MapPrior(), names, 250)
    for share, target in zip(tilted, PAPER_VIEWS_CUT_OFF, strict=True):
        assert share == pytest.approx(target, abs=0.06)  # about 2.5 binomial SEs at n=1000
    # independent cells: both views cut off far less often than on the maps
    assert plain[3] < PAPER_VIEWS_CUT_OFF[3] / 2


def test_pattern_frequencies_are_validated() -> None:
    with pytest.raises(ValueError, match="views_cut_off"):
        MapPrior(views_cut_off=(0.5, 0.5, 0.0, 0.0))
    with pytest.raises(ValueError, match="views_cut_off"):
        MapPrior(views_cut_off=(0.3, 0.3, 0.3, 0.3))


@pytest.mark.parametrize("name", ["MAP7", "MAP8", "MAP11"])
def test_the_imagined_humans_likelihood_is_the_distribution_it_samples(name: str) -> None:
    """Over seeded states (the human's own map often shows no way on these maps), the
    likelihood of the four moves sums to one and matches the sampler's frequencies."""
    grid = load_maps()[name]
    game = Game(grid, RoundParams())
    model = TeamModel(game, HumanSimConfig())
    rng = random.Random(3)
    state = game.initial_state()
    checked = 0
    for _ in range(40):
        moves = [d for d in range(4) if grid.layout.step_table[state.pos][d] >= 0]
        free = state._replace(prev_robot=0)
        probs = {d: model.proposal_likelihood(free, d, game) for d in moves}
        assert sum(probs.values()) == pytest.approx(1.0)
        drawn = Counter(model._move(free, -1, rng, game) for _ in range(3000))
        for d in moves:
            assert drawn[d] / 3000 == pytest.approx(probs[d], abs=0.04)
        checked += 1
        state, _ = game.step(state, rng.choice(moves), 0)
        if state.done:
            state = game.initial_state()
    assert checked == 40
