"""The paper's claim, tested as pre-registered in docs/simulation-results.md ("Bayes-POMCP
against POMCP: protocol"): does learning the user's compliance raise team reward?

Usage: python bench/claim.py [--pairs 200] [--time-ms 5] [--sims N] [--regret-sims N] [--jobs 2]

For each population, Bayes-POMCP and the POMCP ablation (no human model, no belief update)
play the same seeded users on the five simulation maps in turn (``backend/simulate/claim.py``),
with the same decision time (a time bound; the simulation count is not the limit) or, with
``--sims``, the same simulation count (reproducible on any machine). One line per population:

  population=<text> pairs=<n> bayes_mean=<float> pomcp_mean=<float> mean_diff=<float>
  se=<float> z=<float> wilcoxon_p=<float> bayes_ms=<float> pomcp_ms=<float>    (one line)

z is the paired mean difference over its standard error; wilcoxon_p is SciPy's two-sided
signed-rank test on the same pairs (each pair is one user, so pairs are independent).
``--regret-sims N`` also judges every decision against an oracle search of N simulations (true
map, true compliance) and adds, on the same line, ``bayes_regret``, ``pomcp_regret``,
``regret_diff`` (Bayes-POMCP minus POMCP: negative favours Bayes-POMCP), ``regret_se``,
``regret_z`` and ``regret_wilcoxon_p``.
"""

from __future__ import annotations

import argparse
import functools
import statistics
from concurrent.futures import ProcessPoolExecutor

from scipy.stats import wilcoxon

from backend.planning.pomcp import PlannerConfig
from backend.simulate.claim import Pair, compare, play_pair

POPULATIONS = (
    "static:psi=0.7,theta=0.05",
    "static:psi=0.7,theta=0.95",
    "static:psi=0.7,theta=beta(75,25)",
    "static:psi=0.5,theta=beta(20,80)",
    "dynamic:psi=0.7,theta=beta(50,50),rule=dislikes_take_control",
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--pairs", type=int, default=200)
    parser.add_argument("--time-ms", type=float, default=5.0, help="decision time")
    parser.add_argument("--sims", type=int, default=None,
                        help="a simulation count instead of the time bound")
    parser.add_argument("--regret-sims", type=int, default=0,
                        help="oracle simulations per judged decision (0: no regret)")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--populations", nargs="*", default=list(POPULATIONS))
    args = parser.parse_args()
    search = (PlannerConfig(n_sims=args.sims) if args.sims else
              PlannerConfig(n_sims=1_000_000, max_time_s=args.time_ms / 1e3))
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        for population in args.populations:
            play = functools.partial(play_pair, population, search=search,
                                     regret_sims=args.regret_sims)
            rows = list(pool.map(play, range(args.pairs), chunksize=4))
            result = compare(rows)
            diffs = [r.bayes - r.pomcp for r in rows]
            p_value = float(wilcoxon(diffs).pvalue) if any(diffs) else 1.0
            print(f"population={population} pairs={result.pairs} "
                  f"bayes_mean={result.bayes_mean:.2f} pomcp_mean={result.pomcp_mean:.2f} "
                  f"mean_diff={result.mean_diff:.2f} se={result.se:.2f} z={result.z:.2f} "
                  f"wilcoxon_p={p_value:.4f} "
                  f"bayes_ms={statistics.fmean(r.bayes_ms for r in rows):.1f} "
                  f"pomcp_ms={statistics.fmean(r.pomcp_ms for r in rows):.1f}"
                  + (regret_fields(rows) if args.regret_sims else ""), flush=True)


def regret_fields(rows: list[Pair]) -> str:
    result = compare(rows, metric="regret")
    diffs = [r.bayes_regret - r.pomcp_regret for r in rows]
    p_value = float(wilcoxon(diffs).pvalue) if any(diffs) else 1.0
    return (f" bayes_regret={result.bayes_mean:.3f} pomcp_regret={result.pomcp_mean:.3f} "
            f"regret_diff={result.mean_diff:.3f} regret_se={result.se:.3f} "
            f"regret_z={result.z:.2f} regret_wilcoxon_p={p_value:.4f}")


if __name__ == "__main__":
    main()
