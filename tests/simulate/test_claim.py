"""The paired comparison behind bench/claim.py."""

from __future__ import annotations

import math
import random

import pytest

from backend.domain import RoundParams
from backend.episodes import play_round
from backend.humans import parse_population
from backend.map_library import load_maps
from backend.planning.pomcp import PlannerConfig
from backend.policies.base import NoAssistPolicy
from backend.policies.planner import PlannerPolicy, oracle, pomcp
from backend.simulate.claim import (
    CLAIM_MAPS,
    Pair,
    compare,
    decision_regret,
    oracle_counts,
    play_pair,
)

POPULATION = "static:psi=0.7,theta=0.95"


def test_a_pair_plays_both_planners_on_the_same_seeded_user_and_map() -> None:
    search = PlannerConfig(n_sims=5)
    pair = play_pair(POPULATION, 6, search)
    again = play_pair(POPULATION, 6, search)  # seeded: the same scores again (not timings)
    assert (pair.bayes, pair.pomcp) == (again.bayes, again.pomcp)
    # pair 6 plays map 6 mod 5 with seed 6; POMCP's half is that round exactly
    grid = load_maps()[CLAIM_MAPS[1]]
    (factory,) = parse_population(POPULATION)
    alone = play_round(grid, factory(grid), PlannerPolicy(pomcp(search)), RoundParams(),
                       random.Random(6))
    assert pair.pomcp == alone.score
    assert pair.bayes_ms > 0 and pair.pomcp_ms > 0


def test_compare_is_the_paired_mean_difference_over_its_standard_error() -> None:
    pairs = [Pair(10, 4, 1, 1), Pair(0, 2, 1, 1), Pair(5, 1, 1, 1)]
    result = compare(pairs)
    diffs = [6, -2, 4]
    mean = sum(diffs) / 3
    se = math.sqrt(sum((d - mean) ** 2 for d in diffs) / 2) / math.sqrt(3)
    assert (result.pairs, result.mean_diff, result.se) == (3, pytest.approx(mean),
                                                           pytest.approx(se))
    assert result.z == pytest.approx(mean / se)
    assert (result.bayes_mean, result.pomcp_mean) == (pytest.approx(5), pytest.approx(7 / 3))


def test_compare_on_regret_takes_the_paired_difference_of_the_regrets() -> None:
    pairs = [Pair(0, 0, 1, 1, 2.0, 5.0), Pair(0, 0, 1, 1, 1.0, 1.0), Pair(0, 0, 1, 1, 3.0, 6.0)]
    result = compare(pairs, metric="regret")
    assert (result.bayes_mean, result.pomcp_mean) == (pytest.approx(2), pytest.approx(4))
    assert result.mean_diff == pytest.approx(-2)  # Bayes-POMCP regrets less: negative
    assert result.se == pytest.approx(math.sqrt(3) / math.sqrt(3))


def test_the_oracle_is_told_each_populations_compliance_as_counts() -> None:
    def counts(text: str) -> tuple[int, int]:
        (factory,) = parse_population(text)
        return oracle_counts(factory)

    assert counts("static:psi=0.7,theta=beta(75,25)") == (75, 25)
    assert counts("static:psi=0.7,theta=0.95") == (95, 5)
    assert counts("static:psi=0.7,theta=0.0") == (1, 100)  # a Beta needs counts above 0
    assert counts("dynamic:psi=0.7,theta=beta(50,50),rule=dislikes_take_control") == (50, 50)


def test_regret_is_lower_for_the_oracle_than_for_a_robot_that_never_helps() -> None:
    grid = load_maps()["MAP4"]
    (factory,) = parse_population("static:psi=0.7,theta=beta(75,25)")
    search = PlannerConfig(n_sims=200)
    judged = {}
    for name, policy in (("oracle", oracle(grid, (75, 25), search)),
                         ("never", NoAssistPolicy())):
        result = play_round(grid, factory(grid), policy, RoundParams(), random.Random(3))
        judged[name] = decision_regret(grid, result, (75, 25), 200, random.Random(3))
    assert judged["oracle"] < judged["never"]
