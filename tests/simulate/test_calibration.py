"""The calibration check behind bench/calibration.py: its statistics on synthetic samples with
a known answer, and its collectors on a few small seeded rounds."""

from __future__ import annotations

import math
import random

import pytest

from backend.domain import RoundParams
from backend.episodes import play_round
from backend.humans import parse_population
from backend.map_library import load_maps
from backend.planning.pomcp import PlannerConfig
from backend.policies.planner import PlannerPolicy, WorldModel, bayes_pomcp
from backend.simulate.calibration import (
    CELL_QUANTITIES,
    DEFAULT_POPULATION,
    MISREAD_CLEAR,
    MISREAD_FOG,
    NEXT_PROPOSAL,
    NEXT_PROPOSAL_TOP,
    ROOT_VALUE,
    SLIPPERY_READS_SAFE,
    SLIPPERY_READS_SLIPPERY,
    SLIPPERY_UNSEEN,
    RecordingPolicy,
    RoundSamples,
    RoundTask,
    Sample,
    clustered_se,
    format_reliability,
    play_calibration_round,
    reliability,
    round_seed,
    tables,
)

MAPS = ("MAP4", "MAP5")


def coin_samples(n: int, seed: int, bias: float = 0.0, quantity: str = "q") -> list[Sample]:
    """Predictions drawn uniformly; each outcome a coin with the prediction plus ``bias``."""
    rng = random.Random(seed)
    out = []
    for i in range(n):
        p = rng.random()
        truth = min(1.0, max(0.0, p + bias))
        out.append(Sample(quantity, i, p, float(rng.random() < truth)))
    return out


# --- statistics --------------------------------------------------------------------------


def test_bins_count_mean_and_standard_error_by_hand() -> None:
    rows = [Sample("q", 0, 0.05, 1.0), Sample("q", 0, 0.05, 0.0), Sample("q", 1, 0.05, 0.0),
            Sample("q", 1, 0.05, 0.0), Sample("q", 2, 1.0, 1.0), Sample("other", 3, 0.5, 1.0)]
    table = reliability("q", rows)
    assert table.n == 5 and table.rounds == 3
    low, high = table.bins  # the empty bins are left out; 1.0 falls in the last bin
    assert (low.lo, low.n, low.clusters) == (0.0, 4, 2)
    assert low.mean_predicted == pytest.approx(0.05) and low.observed == 0.25
    assert low.se == pytest.approx(math.sqrt(0.25 * 0.75 / 4))
    assert low.se_null == pytest.approx(math.sqrt(4 * 0.05 * 0.95) / 4)
    assert high.hi == pytest.approx(1.0)
    assert (high.n, high.gap, high.z, high.ok) == (1, 0.0, 0.0, True)
    assert table.ece == pytest.approx(4 * 0.2 / 5)
    text = format_reliability(table)
    assert "[0.0,0.1)" in text and "[0.9,1.0]" in text and "ECE 0.1600" in text


def test_clustered_standard_error() -> None:
    # cluster sums of deviations +1 and -1: sqrt(2/1 * 2) / 4
    assert clustered_se([1.0, 1.0, 0.0, 0.0], [0, 0, 1, 1]) == pytest.approx(0.5)
    assert math.isnan(clustered_se([1.0, 0.0], [7, 7]))  # one cluster: no estimate
    # copies within a round add no information: the clustered SE barely moves
    base = [float(i % 3 == 0) for i in range(60)]
    once = clustered_se(base, list(range(60)))
    thrice = clustered_se(base * 3, list(range(60)) * 3)
    assert thrice == pytest.approx(once, rel=0.01)


def test_calibrated_coins_have_an_ece_near_zero() -> None:
    table = reliability("q", coin_samples(5000, seed=3))
    assert len(table.bins) == 10 and table.n == 5000
    # 10 bins of ~500 draws: each gap's SE is at most 0.023, so the mean |gap| stays small
    assert table.ece < 0.03
    assert table.status in ("calibrated", "consistent")
    assert not table.verdict.startswith("MISCALIBRATED")


def test_a_biased_predictor_is_flagged() -> None:
    table = reliability("q", coin_samples(2000, seed=4, bias=-0.15))  # says 15 points too much
    assert table.status == "miscalibrated" and table.verdict.startswith("MISCALIBRATED")
    assert table.ece > 0.1
    assert len(table.outside) >= 5


def test_a_certain_prediction_that_fails_is_flagged() -> None:
    rows = [Sample("q", i, 0.0, float(i < 3)) for i in range(20)]
    table = reliability("q", rows)
    assert table.status == "miscalibrated"
    # ... and certain predictions that hold are calibrated, though every SE is 0
    exact = reliability("q", [Sample("q", i, float(i % 2), float(i % 2)) for i in range(20)])
    assert exact.status == "calibrated" and exact.ece == 0.0


def test_values_are_binned_over_their_range() -> None:
    rng = random.Random(5)
    fair = [Sample(ROOT_VALUE, i, v, v + rng.gauss(0, 3))
            for i, v in enumerate(rng.uniform(-20, 30) for _ in range(1000))]
    table = reliability(ROOT_VALUE, fair, kind="value")
    assert table.bins[0].lo == pytest.approx(min(s.predicted for s in fair))
    assert table.bins[-1].hi == pytest.approx(max(s.predicted for s in fair))
    assert table.status in ("calibrated", "consistent") and table.ece < 0.6
    hopeful = [Sample(s.quantity, s.round_id, s.predicted + 5, s.observed) for s in fair]
    optimistic = reliability(ROOT_VALUE, hopeful, kind="value")
    assert optimistic.status == "miscalibrated"
    assert optimistic.mean_observed - optimistic.mean_predicted == pytest.approx(-5, abs=0.5)


def test_probabilities_outside_the_unit_interval_are_refused() -> None:
    with pytest.raises(ValueError, match="outside"):
        reliability("q", [Sample("q", 0, 1.5, 1.0)])


# --- collectors on real rounds -----------------------------------------------------------


def play(world_model: WorldModel) -> list[RoundSamples]:
    return [play_calibration_round(RoundTask(name, r, 2 * i + r, seed=11, sims=30,
                                             world_model=world_model, map_id=i))
            for i, name in enumerate(MAPS) for r in range(2)]


@pytest.fixture(scope="module")
def belief_rounds() -> list[RoundSamples]:
    return play("belief")


def test_every_quantity_is_collected_with_probabilities_in_range(
        belief_rounds: list[RoundSamples]) -> None:
    samples = [s for r in belief_rounds for s in r.samples]
    assert all(r.searched > 0 and r.turns >= r.searched for r in belief_rounds)
    assert {s.round_id for s in samples} == {0, 1, 2, 3}
    for table in tables(samples, cluster_by="map"):
        assert table.n > 0, table.quantity
        assert (table.rounds, table.maps) == (4, 2) and len(table.bins) >= 1
        assert all(b.clusters <= 2 for b in table.bins)
    for s in samples:
        if s.quantity != ROOT_VALUE:
            assert 0.0 <= s.predicted <= 1.0 and s.observed in (0.0, 1.0), s
    # cells are ice whose truth is not revealed; the reading splits them
    grids = load_maps()
    for s in samples:
        if s.quantity in CELL_QUANTITIES:
            lay = grids[MAPS[s.round_id // 2]].layout
            assert s.item not in (lay.start, lay.goal) and not lay.holes >> s.item & 1
            if s.quantity == MISREAD_FOG:
                assert lay.fog >> s.item & 1
            if s.quantity == MISREAD_CLEAR:
                assert not lay.fog >> s.item & 1
    # one next-proposal sample per possible action and decision: each decision's predictions
    # add up to 1 and exactly one of its samples came true
    proposals = [s for s in samples if s.quantity == NEXT_PROPOSAL]
    decisions = sum(1 for s in samples if s.quantity == NEXT_PROPOSAL_TOP)
    assert sum(s.observed for s in proposals) == decisions
    assert sum(s.predicted for s in proposals) == pytest.approx(decisions)


def test_with_the_true_map_the_cells_are_predicted_exactly() -> None:
    rounds = play("true_map")
    samples = [s for r in rounds for s in r.samples]
    grids = load_maps()
    cells = [s for s in samples if s.quantity in CELL_QUANTITIES]
    assert {SLIPPERY_READS_SAFE, SLIPPERY_UNSEEN, MISREAD_FOG, MISREAD_CLEAR} <= {
        s.quantity for s in cells}
    for s in cells:
        grid = grids[MAPS[s.round_id // 2]]
        truth = grid.human_errors if s.quantity.startswith("misread") else grid.slippery
        assert s.predicted == s.observed == float(truth >> s.item & 1), s
    slippery = [s for s in cells if s.quantity in (SLIPPERY_READS_SLIPPERY, SLIPPERY_READS_SAFE,
                                                  SLIPPERY_UNSEEN)]
    assert slippery and any(s.observed for s in slippery)
    for quantity in CELL_QUANTITIES:
        table = reliability(quantity, samples)
        assert table.ece == 0.0 and table.status in ("calibrated", "no data")


def test_recording_changes_no_decision() -> None:
    grid = load_maps()["MAP5"]
    (factory,) = parse_population(DEFAULT_POPULATION)
    results = []
    for wrap in (False, True):
        policy = PlannerPolicy(bayes_pomcp(PlannerConfig(n_sims=20)))
        robot = RecordingPolicy(policy) if wrap else policy
        results.append(play_round(grid, factory(grid), robot, RoundParams(),
                                  random.Random(round_seed(1, "MAP5", 0))))
    bare, recorded = results
    assert [r.outcome.robot_action for r in bare.steps] == [
        r.outcome.robot_action for r in recorded.steps]
    assert bare.score == recorded.score
