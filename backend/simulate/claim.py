"""The paired comparison behind the paper's claim (Bayes-POMCP beats POMCP), as pre-registered
in docs/simulation-results.md: pair ``index`` plays map ``index mod 5`` of the five simulation
maps with seed ``index``, once with each planner, against a fresh user of one population, so
both meet the same simulated-human randomness. ``bench/claim.py`` runs it per population; the
test suite runs the population where the protocol found the planner ahead.
"""

from __future__ import annotations

import math
import random
import statistics
from collections.abc import Sequence
from dataclasses import dataclass

from backend.domain import RoundParams
from backend.episodes import play_round
from backend.humans import parse_population
from backend.map_library import load_maps
from backend.planning.pomcp import PlannerConfig
from backend.policies.planner import PlannerPolicy, bayes_pomcp, pomcp

CLAIM_MAPS = ("MAP4", "MAP5", "MAP7", "MAP10", "MAP12")


@dataclass(frozen=True)
class Pair:
    bayes: float  # team reward of Bayes-POMCP
    pomcp: float
    bayes_ms: float  # mean milliseconds per searched decision
    pomcp_ms: float


def play_pair(population: str, index: int, search: PlannerConfig) -> Pair:
    """One pair: both planners with the same ``search`` settings on the same user and seed."""
    grid = load_maps()[CLAIM_MAPS[index % len(CLAIM_MAPS)]]
    (factory,) = parse_population(population)
    scores: list[float] = []
    times: list[float] = []
    for config in (bayes_pomcp(search), pomcp(search)):
        result = play_round(grid, factory(grid), PlannerPolicy(config), RoundParams(),
                            random.Random(index))
        scores.append(result.score)
        searched = [r.decision_seconds for r in result.steps if r.decision_info.get("searched")]
        times.append(1e3 * statistics.fmean(searched) if searched else 0.0)
    return Pair(scores[0], scores[1], times[0], times[1])


@dataclass(frozen=True)
class Comparison:
    pairs: int
    bayes_mean: float
    pomcp_mean: float
    mean_diff: float
    se: float

    @property
    def z(self) -> float:
        return self.mean_diff / self.se if self.se else 0.0


def compare(pairs: Sequence[Pair]) -> Comparison:
    diffs = [p.bayes - p.pomcp for p in pairs]
    se = statistics.stdev(diffs) / math.sqrt(len(diffs)) if len(diffs) > 1 else 0.0
    return Comparison(len(pairs), statistics.fmean(p.bayes for p in pairs),
                      statistics.fmean(p.pomcp for p in pairs), statistics.fmean(diffs), se)
