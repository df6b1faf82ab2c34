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

from backend.domain import Game, RoundParams
from backend.domain.actions import RobotAction
from backend.domain.grid import GridMap
from backend.domain.views import robot_view
from backend.episodes import RoundResult, play_round
from backend.humans import BetaSpec, parse_population
from backend.humans.population import HumanFactory
from backend.map_library import load_maps
from backend.planning.pomcp import PlannerConfig
from backend.policies.planner import PlannerPolicy, bayes_pomcp, oracle, pomcp

CLAIM_MAPS = ("MAP4", "MAP5", "MAP7", "MAP10", "MAP12")


@dataclass(frozen=True)
class Pair:
    bayes: float  # team reward of Bayes-POMCP
    pomcp: float
    bayes_ms: float  # mean milliseconds per searched decision
    pomcp_ms: float
    bayes_regret: float = math.nan  # mean per-decision regret against the oracle
    pomcp_regret: float = math.nan


def play_pair(population: str, index: int, search: PlannerConfig,
              regret_sims: int = 0) -> Pair:
    """One pair: both planners with the same ``search`` settings on the same user and seed.
    ``regret_sims`` > 0 also scores every decision against the oracle (``decision_regret``)."""
    grid = load_maps()[CLAIM_MAPS[index % len(CLAIM_MAPS)]]
    (factory,) = parse_population(population)
    scores: list[float] = []
    times: list[float] = []
    regrets: list[float] = []
    for config in (bayes_pomcp(search), pomcp(search)):
        result = play_round(grid, factory(grid), PlannerPolicy(config), RoundParams(),
                            random.Random(index))
        scores.append(result.score)
        searched = [r.decision_seconds for r in result.steps if r.decision_info.get("searched")]
        times.append(1e3 * statistics.fmean(searched) if searched else 0.0)
        if regret_sims:
            regrets.append(decision_regret(grid, result, oracle_counts(factory), regret_sims,
                                           random.Random(index)))
    if regrets:
        return Pair(scores[0], scores[1], times[0], times[1], regrets[0], regrets[1])
    return Pair(scores[0], scores[1], times[0], times[1])


def oracle_counts(factory: HumanFactory, scale: float = 100.0) -> tuple[int, ...]:
    """The compliance the oracle is told, as Beta counts: a Beta user's own counts, a fixed
    probability p as (100p, 100(1-p)); a dynamic user's starting counts (its compliance then
    drifts, so the oracle is an approximate bound for it). A user who answers interruptions
    and take-controls differently gets counts per intervention type (with and without an
    explanation alike)."""
    by_kind = factory.by_kind
    if by_kind:
        per = {kind: _counts(value, scale) for kind, value in by_kind.items()}
        base = _counts(factory.compliance, scale) if factory.compliance is not None else None
        rows: list[int] = []
        for action in (RobotAction.INTERRUPT, RobotAction.TAKE_CONTROL,
                       RobotAction.INTERRUPT_EXPLAIN, RobotAction.TAKE_CONTROL_EXPLAIN):
            found = per.get(action.kind, base)
            assert found is not None  # a typed user gives both kinds or a theta
            rows.extend(found)
        return tuple(rows)
    return _counts(factory.compliance, scale)


def _counts(c: object, scale: float) -> tuple[int, int]:
    if isinstance(c, BetaSpec):
        return max(1, round(c.a)), max(1, round(c.b))
    assert isinstance(c, int | float)
    return max(1, round(scale * c)), max(1, round(scale * (1 - c)))


def decision_regret(grid: GridMap, result: RoundResult, compliance: tuple[int, ...],
                    sims: int, rng: random.Random) -> float:
    """Mean regret per decision of a played round, judged by the oracle (true map, true
    compliance, ``sims`` simulations per search). At each state the robot met, two independent
    oracle searches run: the first names the best answer, the second values it and the answer
    the robot gave, and the regret is the difference. Valuing with the search that chose would
    add the maximum of noisy estimates to every decision (a bias of several points at a few
    hundred simulations); with two searches the estimate is unbiased for the choice the first
    search made, and may be negative on a single decision. Every policy is judged by the same
    oracle, so the paired difference does not carry the falls' luck that dominates the spread
    of team reward. Turns on which the robot had no choice (a sensor check, or the rules forbid
    an intervention) are left out, whatever the policy; a round without any counts as 0."""
    game = Game(grid, result.params)
    regrets: list[float] = []
    for record in result.steps:
        outcome = record.outcome
        if outcome.human_action.is_detect or not game.can_intervene(outcome.before):
            continue
        view = robot_view(game, outcome.before, outcome.human_action)
        chooser, valuer = (oracle(grid, compliance, PlannerConfig(n_sims=sims), reuse_tree=False)
                           for _ in range(2))
        best = chooser.decide(view, rng).action
        values = valuer.decide(view, rng).info.get("action_values") or {}
        best_value = values.get(RobotAction(best).name.lower())
        chosen = values.get(RobotAction(outcome.robot_action).name.lower())
        if best_value is None or chosen is None:
            continue  # the valuing search never tried one of them: nothing to judge by
        regrets.append(best_value - chosen)
    return statistics.fmean(regrets) if regrets else 0.0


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


def compare(pairs: Sequence[Pair], *, metric: str = "reward") -> Comparison:
    """The paired comparison on team reward, or with ``metric="regret"`` on per-decision
    regret (there lower is better; ``mean_diff`` is still Bayes-POMCP minus POMCP)."""
    if metric == "regret":
        diffs = [p.bayes_regret - p.pomcp_regret for p in pairs]
        se = statistics.stdev(diffs) / math.sqrt(len(diffs)) if len(diffs) > 1 else 0.0
        return Comparison(len(pairs), statistics.fmean(p.bayes_regret for p in pairs),
                          statistics.fmean(p.pomcp_regret for p in pairs),
                          statistics.fmean(diffs), se)
    diffs = [p.bayes - p.pomcp for p in pairs]
    se = statistics.stdev(diffs) / math.sqrt(len(diffs)) if len(diffs) > 1 else 0.0
    return Comparison(len(pairs), statistics.fmean(p.bayes for p in pairs),
                      statistics.fmean(p.pomcp for p in pairs), statistics.fmean(diffs), se)
