"""The paper's claim, tested as pre-registered in docs/simulation-results.md ("Bayes-POMCP
against POMCP: protocol"): does learning the user's compliance raise team reward?

Usage: python bench/claim.py [--pairs 200] [--time-ms 10] [--jobs 2]

For each population, Bayes-POMCP and the POMCP ablation (no human model, no belief update)
play the same seeded users on the five simulation maps in turn (pair i uses map i mod 5 and
seed i), with the same decision time (a time bound only; the simulation count is not the
limit). One line per population:

  population=<text> pairs=<n> bayes_mean=<float> pomcp_mean=<float> mean_diff=<float>
  se=<float> z=<float> wilcoxon_p=<float> bayes_ms=<float> pomcp_ms=<float>    (one line)

The z statistic is the paired mean difference over its standard error; wilcoxon_p is SciPy's
two-sided signed-rank test on the same pairs (each pair is one user, so pairs are independent).
"""

from __future__ import annotations

import argparse
import math
import random
import statistics
from concurrent.futures import ProcessPoolExecutor

from scipy.stats import wilcoxon

from backend.domain import RoundParams
from backend.episodes import play_round
from backend.humans import parse_population
from backend.map_library import load_maps
from backend.planning.pomcp import PlannerConfig
from backend.policies.planner import PlannerPolicy, bayes_pomcp, pomcp

MAPS = ("MAP4", "MAP5", "MAP7", "MAP10", "MAP12")
POPULATIONS = (
    "static:psi=0.7,theta=0.05",
    "static:psi=0.7,theta=0.95",
    "static:psi=0.7,theta=beta(75,25)",
    "static:psi=0.5,theta=beta(20,80)",
    "dynamic:psi=0.7,theta=beta(50,50),rule=dislikes_take_control",
)


def pair(job: tuple[str, int, float]) -> tuple[float, float, float, float]:
    """(bayes score, pomcp score, bayes ms per decision, pomcp ms per decision)."""
    population, index, time_s = job
    grid = load_maps()[MAPS[index % len(MAPS)]]
    (factory,) = parse_population(population)
    out: list[float] = []
    times: list[float] = []
    search = PlannerConfig(n_sims=1_000_000, max_time_s=time_s)
    for config in (bayes_pomcp(search), pomcp(search)):
        result = play_round(grid, factory(grid), PlannerPolicy(config), RoundParams(),
                            random.Random(index))
        out.append(result.score)
        searched = [r.decision_seconds for r in result.steps if r.decision_info.get("searched")]
        times.append(1e3 * statistics.fmean(searched) if searched else 0.0)
    return out[0], out[1], times[0], times[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--pairs", type=int, default=200)
    parser.add_argument("--time-ms", type=float, default=10.0, help="decision time")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--populations", nargs="*", default=list(POPULATIONS))
    args = parser.parse_args()
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        for population in args.populations:
            jobs = [(population, i, args.time_ms / 1e3) for i in range(args.pairs)]
            rows = list(pool.map(pair, jobs, chunksize=4))
            diffs = [b - p for b, p, _, _ in rows]
            mean = statistics.fmean(diffs)
            se = statistics.stdev(diffs) / math.sqrt(len(diffs))
            p_value = float(wilcoxon(diffs).pvalue) if any(diffs) else 1.0
            print(f"population={population} pairs={len(rows)} "
                  f"bayes_mean={statistics.fmean(r[0] for r in rows):.2f} "
                  f"pomcp_mean={statistics.fmean(r[1] for r in rows):.2f} "
                  f"mean_diff={mean:.2f} se={se:.2f} z={mean / se if se else 0.0:.2f} "
                  f"wilcoxon_p={p_value:.4f} "
                  f"bayes_ms={statistics.fmean(r[2] for r in rows):.1f} "
                  f"pomcp_ms={statistics.fmean(r[3] for r in rows):.1f}", flush=True)


if __name__ == "__main__":
    main()
