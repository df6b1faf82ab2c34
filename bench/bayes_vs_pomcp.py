"""Paired comparison of Bayes-POMCP with both POMCP ablations on one map, with a z statistic.

Usage: python bench/bayes_vs_pomcp.py [--seeds 40] [--map MAP4] [--sims 100] [--rollout R]

Plays the expertise population (four static users, compliance Beta(75,25)) on one map for
each seed with Bayes-POMCP, the paper's POMCP baseline (no human model, no belief update, a
random walker in the rollouts) and the clean ablation (only the compliance model removed).
Every agent meets the same simulated-human randomness. Prints one line per comparison:

  versus=<agent> pairs=<n> mean_diff=<float> se=<float> z=<float> bayes_mean=<float>

This is a benchmark, not a test: at the sizes a test suite can afford the difference is not
significant (see docs/simulation-results.md).
"""

from __future__ import annotations

import argparse
import math
import statistics
from concurrent.futures import ProcessPoolExecutor

from backend.simulate.experiments import POPULATIONS, EpisodeSpec, play_episode

AGENTS = ("bayes_pomcp", "pomcp_random_walk", "pomcp")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=40)
    parser.add_argument("--map", default="MAP4")
    parser.add_argument("--sims", type=int, default=100)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--rollout", default="uniform", help="uniform | no_assist | estimate")
    args = parser.parse_args()
    users = POPULATIONS["expertise"]
    specs = [EpisodeSpec(a, args.map, s, "expertise", u, n_sims=args.sims, max_steps=80,
                         world_model="belief", rollout=args.rollout)
             for s in range(args.seeds) for u in users for a in AGENTS]
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        rows = list(pool.map(play_episode, specs, chunksize=4))
    score = {(sp.agent, sp.seed, sp.user): float(r["score"])
             for sp, r in zip(specs, rows, strict=True)}
    bayes = [score[("bayes_pomcp", s, u)] for s in range(args.seeds) for u in users]
    for other in AGENTS[1:]:
        diffs = [score[("bayes_pomcp", s, u)] - score[(other, s, u)]
                 for s in range(args.seeds) for u in users]
        mean = statistics.fmean(diffs)
        se = statistics.stdev(diffs) / math.sqrt(len(diffs))
        print(f"versus={other} pairs={len(diffs)} mean_diff={mean:.2f} se={se:.2f} "
              f"z={mean / se:.2f} bayes_mean={statistics.fmean(bayes):.2f}")


if __name__ == "__main__":
    main()
