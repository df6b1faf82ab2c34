"""Calibration check of Bayes-POMCP's predictions (issue 27, item 1).

Usage: python bench/calibration.py [--maps MAP1 ... MAP13] [--rounds 4] [--sims 100]
       [--population SPEC] [--seed 0] [--jobs 2] [--world-model belief|robot_map|true_map]
       [--bins 10] [--cluster map|round]

Plays ``--rounds`` seeded rounds per map (Bayes-POMCP against the simulated humans of
``--population``, default static:psi=0.7,theta=beta(75,25)) and, at every decision where the
robot searched, compares what the search tree predicts with what happened
(``backend/simulate/calibration.py`` says exactly how each quantity is read):

* slippery|...   a not yet revealed ice cell is slippery, split by the robot's reading of it
                 (reads slippery, reads safe, has not seen): the share of root worlds, against
                 the true map;
* misread|...    the human misreads an unrevealed ice cell (fogged, clear);
* next proposal  the human's next action after the chosen robot answer (one sample per
                 possible action), and (top) the most likely one;
* team falls     the team falls this turn;
* root value     the chosen action's value against the realised discounted return-to-go
                 (mean predicted, mean realised, their difference with its SE, and a table).

For each quantity one table over bins of the prediction (10 equal bins of [0, 1]; for the
value, of the predictions' range; empty bins are left out): n, the maps (or rounds) its
samples come from, mean predicted, observed frequency (mean realised return), ``se`` =
sqrt(p(1-p)/n) of the observed frequency (for the value: the SD of realised - predicted over
sqrt(n)), ``se_cl`` the gap's SE clustered by map (``--cluster``), the gap (observed -
predicted), z = gap over the largest of se, the SE under calibration (sqrt(sum p(1-p))/n) and
se_cl, and ok = |z| <= 2. Then the expected calibration error (count-weighted mean |gap|), a
chi-square test of all bins' z and a verdict: calibrated (every bin within 2 SE), consistent
(some bins outside, no more than chance allows: p >= 0.01) or MISCALIBRATED.

The samples are not independent: every decision of a round adds one sample per unrevealed
cell, a round has dozens of decisions and every round on a map meets the same truth, so the
plain binomial ``se`` is far too small; ``se_cl`` (maps are independent) is the honest one.
With few maps it rests on few clusters: a run on two maps is a smoke test.
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor

from backend.map_library import load_maps
from backend.policies.planner import WORLD_MODELS
from backend.simulate.calibration import (
    DEFAULT_POPULATION,
    PAPER_MAPS,
    ROOT_VALUE,
    RoundTask,
    Sample,
    format_reliability,
    format_value_summary,
    play_calibration_round,
    tables,
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--maps", nargs="+", default=list(PAPER_MAPS))
    parser.add_argument("--rounds", type=int, default=4, help="rounds per map")
    parser.add_argument("--sims", type=int, default=100, help="simulations per decision")
    parser.add_argument("--population", default=DEFAULT_POPULATION,
                        help="simulated humans (backend.humans.population; ';' joins specs, "
                             "rounds take them in turn)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--world-model", choices=WORLD_MODELS, default="belief")
    parser.add_argument("--bins", type=int, default=10)
    parser.add_argument("--cluster", choices=("map", "round"), default="map",
                        help="the unit whose samples may be correlated (default: map)")
    args = parser.parse_args()
    if args.rounds < 1 or args.sims < 1 or args.jobs < 1 or args.bins < 1:
        parser.error("--rounds, --sims, --jobs and --bins must be at least 1")
    known = load_maps()
    unknown = [m for m in args.maps if m not in known]
    if unknown:
        parser.error(f"unknown map(s): {', '.join(unknown)}")
    tasks = [RoundTask(map_name, r, i * args.rounds + r, args.seed, args.sims,
                       args.population, args.world_model, map_id=i)
             for i, map_name in enumerate(args.maps) for r in range(args.rounds)]
    started = time.perf_counter()
    if args.jobs == 1:
        rounds = [play_calibration_round(task) for task in tasks]
    else:
        with ProcessPoolExecutor(max_workers=args.jobs) as pool:
            rounds = list(pool.map(play_calibration_round, tasks))
    elapsed = time.perf_counter() - started
    samples: list[Sample] = [s for r in rounds for s in r.samples]
    print(f"calibration of bayes_pomcp: maps={' '.join(args.maps)} rounds={len(tasks)} "
          f"({args.rounds} per map) sims={args.sims} world_model={args.world_model} "
          f"population={args.population} seed={args.seed} seconds={elapsed:.1f}")
    print(f"turns={sum(r.turns for r in rounds)} searched={sum(r.searched for r in rounds)} "
          f"(without a readable next proposal: {sum(r.unread for r in rounds)}); "
          f"rounds cut off by the turn limit: {sum(r.truncated for r in rounds)}")
    print(f"samples are not independent (one per cell and decision; every round on a map "
          f"meets the same truth): se_cl is clustered by {args.cluster}\n")
    results = tables(samples, n_bins=args.bins, cluster_by=args.cluster)
    for table in results:
        print(format_reliability(table))
        if table.quantity == ROOT_VALUE and table.n:
            print(format_value_summary(table, samples))
        print()
    print("summary")
    width = max(len(t.quantity) for t in results)
    for table in results:
        print(f"  {table.quantity:<{width}} n={table.n:<6} mean_pred={table.mean_predicted:8.3f}"
              f" observed={table.mean_observed:8.3f} ECE={table.ece:7.4f}  {table.status}",
              flush=True)


if __name__ == "__main__":
    main()
