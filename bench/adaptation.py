"""Adaptation benchmark (issue 27, item 4): does Bayes-POMCP's mix of answers move toward what
works for a user who answers interruptions and take-controls differently?

Usage: python bench/adaptation.py [--pairs N] [--sims N] [--regret-sims N] [--jobs N]
                                  [--preferred-visits N] [--populations SPEC ...]

Protocol (written before the first run; docs/simulation-results.md, "Adaptation"):

* Populations: ``typed:preset=follows_interrupts`` (complies with interruptions 0.95, undoes
  take-controls 0.95 of the time), ``typed:preset=follows_take_control`` (the reverse),
  ``typed:preset=never`` and ``typed:preset=always``; psi 0.7, no explanation bonus.
* Agents: ``bayes_pomcp`` and ``pomcp`` (no compliance model), shipped defaults, ``--sims``
  simulations per decision (100, the studies' budget).
* Pairs: pair i plays map i mod 5 of the claim maps (MAP4, MAP5, MAP7, MAP10, MAP12) with seed
  i for both agents (``backend.simulate.claim``), so the difference removes map and user noise.
* Per agent and population: interventions per turn and the share of interventions that are
  take-controls, in turns 1-15 and after; team reward; with ``--regret-sims`` the mean
  per-decision regret against the oracle told the user's per-type compliance.
* The right policy differs from the prior's (Beta(1, 1) for every type) for the first two
  populations: there, Bayes-POMCP's take-control share after turn 15 should move toward the
  type the user follows (down for follows_interrupts, up for follows_take_control) and away
  from POMCP's. Decision rule: where Bayes-POMCP's regret is below POMCP's with z >= 2, a
  seeded test joins the suite; otherwise the figures are reported with what explains them.

One line per population and agent, then one comparison line per population.
"""

from __future__ import annotations

import argparse
import math
import random
import statistics
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any

from scipy import stats

from backend.domain import RoundParams
from backend.domain.actions import InterventionKind
from backend.episodes import RoundResult, play_round
from backend.humans import parse_population
from backend.map_library import load_maps
from backend.planning.pomcp import PlannerConfig
from backend.policies.planner import PlannerPolicy, bayes_pomcp, pomcp
from backend.simulate.claim import CLAIM_MAPS, decision_regret, oracle_counts

POPULATIONS = ("typed:preset=follows_interrupts", "typed:preset=follows_take_control",
               "typed:preset=never", "typed:preset=always")
EARLY_TURNS = 15


@dataclass(frozen=True)
class Phases:
    """Counts of one round: turns, interventions and take-controls, early and late."""

    turns: tuple[int, int]
    interventions: tuple[int, int]
    take_controls: tuple[int, int]
    reward: float
    regret: float


def phases(result: RoundResult, regret: float) -> Phases:
    turns, stepped, taken = [0, 0], [0, 0], [0, 0]
    for i, record in enumerate(result.steps):
        late = int(i >= EARLY_TURNS)
        turns[late] += 1
        action = record.outcome.effective_robot_action
        if action.intervenes:
            stepped[late] += 1
            taken[late] += action.kind is InterventionKind.TAKE_CONTROL
    return Phases((turns[0], turns[1]), (stepped[0], stepped[1]), (taken[0], taken[1]),
                  result.score, regret)


def play(job: tuple[str, int, int, int, int | None]) -> tuple[Phases, Phases]:
    population, index, sims, regret_sims, visits = job
    grid = load_maps()[CLAIM_MAPS[index % len(CLAIM_MAPS)]]
    (factory,) = parse_population(population)
    out = []
    prior: dict[str, Any] = {} if visits is None else {"preferred_visits": visits}
    for config in (bayes_pomcp(PlannerConfig(n_sims=sims), **prior),
                   pomcp(PlannerConfig(n_sims=sims), **prior)):
        result = play_round(grid, factory(grid), PlannerPolicy(config), RoundParams(),
                            random.Random(index))
        regret = (decision_regret(grid, result, oracle_counts(factory), regret_sims,
                                  random.Random(index)) if regret_sims else math.nan)
        out.append(phases(result, regret))
    return out[0], out[1]


def _share(rows: list[Phases], late: int) -> tuple[float, float]:
    """(interventions per turn, take-control share of interventions) in one phase."""
    turns = sum(r.turns[late] for r in rows)
    stepped = sum(r.interventions[late] for r in rows)
    taken = sum(r.take_controls[late] for r in rows)
    return stepped / max(1, turns), taken / stepped if stepped else math.nan


def report(population: str, pairs: list[tuple[Phases, Phases]]) -> list[str]:
    lines = []
    for name, rows in (("bayes_pomcp", [b for b, _ in pairs]), ("pomcp", [p for _, p in pairs])):
        early, late = _share(rows, 0), _share(rows, 1)
        regret = statistics.fmean(r.regret for r in rows)
        lines.append(f"population={population} agent={name} pairs={len(rows)} "
                     f"interventions_per_turn_1_15={early[0]:.3f} "
                     f"interventions_per_turn_after={late[0]:.3f} "
                     f"take_control_share_1_15={early[1]:.3f} "
                     f"take_control_share_after={late[1]:.3f} "
                     f"mean_reward={statistics.fmean(r.reward for r in rows):.2f} "
                     f"mean_regret={regret:.3f}")
    for metric in ("reward", "regret"):
        diffs = [getattr(b, metric) - getattr(p, metric) for b, p in pairs]
        if any(math.isnan(d) for d in diffs):
            continue
        mean = statistics.fmean(diffs)
        se = statistics.stdev(diffs) / math.sqrt(len(diffs)) if len(diffs) > 1 else math.nan
        nonzero = [d for d in diffs if d]
        p = stats.wilcoxon(nonzero).pvalue if len(nonzero) >= 10 else math.nan
        lines.append(f"population={population} compare={metric} bayes_minus_pomcp={mean:.3f} "
                     f"se={se:.3f} z={mean / se if se else math.nan:.2f} wilcoxon_p={p:.4f}")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--pairs", type=int, default=40)
    parser.add_argument("--sims", type=int, default=100)
    parser.add_argument("--regret-sims", type=int, default=0)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--populations", nargs="*", default=list(POPULATIONS))
    parser.add_argument("--preferred-visits", type=int, default=None,
                        help="the search prior's weight (default: the shipped one)")
    args = parser.parse_args()
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        for population in args.populations:
            jobs = [(population, i, args.sims, args.regret_sims, args.preferred_visits)
                    for i in range(args.pairs)]
            pairs = list(pool.map(play, jobs))
            for line in report(population, pairs):
                print(line, flush=True)


if __name__ == "__main__":
    main()
