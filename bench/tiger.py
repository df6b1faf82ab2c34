"""The generic POMCP on the discounted Tiger POMDP against exact value iteration.

Usage: python bench/tiger.py [--rollout listen|uniform] [--settings both|range|bellman|paper]
                             [--sims 600,2000,5000] [--episodes 200,100,40] [--raw]

Plays Tiger (gamma 0.95, listening -1 and 85 % accurate, +10 / -100, the tiger re-placed
after an opening) online from a uniform belief at horizons 3, 5 and 10, by default with the
test's budgets and settings (``tests/planning/tiger.py``: ``BUDGETS``, ``solving_config``,
``ListeningTiger``) but more episodes, on seeds the test does not use. Prints per horizon:

  horizon=<H> sims=<N> exact=<float> mean_return=<float> stderr=<float> rel_err=<float>

``exact`` is the optimal expected discounted return V*_H(b0) by value iteration;
``mean_return`` the planner's expected discounted return, estimated without bias by the
performance-difference identity (V*_H(b0) minus the discounted exact regret of each choice
along the episode, so only the planner's choices are random: ``tiger.Episode``), ``stderr``
its standard error over the episodes and ``rel_err`` = (mean_return - exact) / |exact|.
``--raw`` adds a line per horizon: the mean of (raw discounted return - estimate), zero in
expectation, its standard error and the share of decisions that were exactly optimal.
``--settings`` picks the planner's options: both opt-in settings (default), one of them
(exploration_scale="range" or backup="bellman"), or "paper" (neither; c fixed at the reward
range 110). About a minute on one core with the defaults.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the Tiger helper lives in tests

from backend.planning.pomcp import PlannerConfig
from tests.planning import tiger as T

HORIZONS = (3, 5, 10)
FIRST_EPISODE = 10_000  # the test plays episodes from 0


def ints(text: str) -> list[int]:
    values = [int(v) for v in text.split(",")]
    if len(values) != len(HORIZONS) or min(values) < 1:
        raise argparse.ArgumentTypeError("give three positive integers, for horizons 3, 5, 10")
    return values


def config(settings: str, horizon: int, n_sims: int) -> PlannerConfig:
    cfg = T.solving_config(horizon, n_sims)
    if settings == "range":
        return replace(cfg, backup="mean")
    if settings == "bellman":
        return replace(cfg, exploration_scale="fixed", exploration=110.0)
    if settings == "paper":
        return replace(cfg, exploration_scale="fixed", exploration=110.0, backup="mean")
    return cfg


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rollout", choices=("listen", "uniform"), default="listen")
    parser.add_argument("--settings", choices=("both", "range", "bellman", "paper"),
                        default="both")
    parser.add_argument("--sims", type=ints, default=[T.BUDGETS[h] for h in HORIZONS])
    parser.add_argument("--episodes", type=ints, default=[200, 100, 40])
    parser.add_argument("--raw", action="store_true", help="also check the raw returns")
    args = parser.parse_args()
    for horizon, n_sims, episodes in zip(HORIZONS, args.sims, args.episodes, strict=True):
        ev = T.evaluate(horizon, n_sims, episodes, first=FIRST_EPISODE,
                        config=config(args.settings, horizon, n_sims),
                        listening=args.rollout == "listen")
        print(f"horizon={horizon} sims={n_sims} exact={ev.exact:.4f} "
              f"mean_return={ev.mean_return:.4f} stderr={ev.stderr:.4f} "
              f"rel_err={ev.rel_err:.4f}", flush=True)
        if args.raw:
            print(f"horizon={horizon} raw_minus_mean={ev.raw_minus:.4f} "
                  f"se={ev.raw_minus_se:.4f} agreement={ev.agreement:.4f}", flush=True)


if __name__ == "__main__":
    main()
