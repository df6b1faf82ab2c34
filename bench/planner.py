"""Benchmark of the planners' decision time and team reward on the paper's 8x8 maps.

Usage: python bench/planner.py [--quick]

Plays whole rounds against seeded simulated humans on one core and prints, per planner and
simulation budget, one line:

  planner=<name> sims=<n> median_ms=<float> p95_ms=<float> sims_per_s=<float>
  mean_team_reward=<float>            (all on one line)

then, per planner, how many simulations fit into a 300 ms time budget:

  planner=<name> budget_ms=300 median_sims=<int> min_sims=<int>

``--quick`` (under a minute) uses fewer maps and users; the full run uses the five simulation
maps x three seeds x four users.
"""

from __future__ import annotations

import argparse
import random
import statistics
from collections.abc import Callable

from backend.domain import Game, RoundParams, resolve_turn, robot_view
from backend.domain.views import human_view
from backend.episodes import play_round
from backend.humans import BetaSpec, StaticHuman
from backend.map_library import load_maps
from backend.planning.pomcp import PlannerConfig
from backend.policies.planner import (
    PlannerPolicy,
    PlannerPolicyConfig,
    adversarial_bayes_pomcp,
    bayes_pomcp,
    pomcp,
)

SIM_MAPS = ["MAP4", "MAP5", "MAP7", "MAP10", "MAP12"]
PLANNERS: dict[str, Callable[..., PlannerPolicyConfig]] = {
    "bayes_pomcp": bayes_pomcp,
    "adv_bayes_pomcp": adversarial_bayes_pomcp,
    "pomcp": pomcp,
}
USERS = [StaticHuman(1 - eps, BetaSpec(75, 25)) for eps in (0.2, 0.4, 0.6, 0.8)]


def measure(name: str, sims: int, maps: list[str], seeds: list[int],
            users: list[StaticHuman]) -> str:
    all_maps = load_maps()
    times: list[float] = []
    total_sims = 0
    scores: list[float] = []
    for map_name in maps:
        for seed in seeds:
            for user in users:
                policy = PlannerPolicy(PLANNERS[name](PlannerConfig(n_sims=sims)))
                result = play_round(all_maps[map_name], user, policy, RoundParams(),
                                    random.Random(seed))
                scores.append(result.score)
                for record in result.steps:
                    if record.decision_info.get("searched"):
                        times.append(record.decision_seconds)
                        total_sims += int(record.decision_info["n_sims"])
    times.sort()
    p95 = times[min(len(times) - 1, int(0.95 * len(times)))]
    return (f"planner={name} sims={sims} median_ms={statistics.median(times) * 1e3:.2f} "
            f"p95_ms={p95 * 1e3:.2f} sims_per_s={total_sims / sum(times):.0f} "
            f"mean_team_reward={statistics.mean(scores):.2f}")


def budget(name: str, decisions: int, budget_s: float = 0.3) -> str:
    """Simulations completed within a pure time budget at states of a seeded round."""
    grid = load_maps()["MAP4"]
    game = Game(grid)
    human = StaticHuman(0.7, BetaSpec(75, 25))
    rng = random.Random(5)
    state = game.initial_state()
    counts: list[int] = []
    config = PlannerConfig(n_sims=0, max_time_s=budget_s)
    while not state.done and len(counts) < decisions:
        action = human.act(human_view(game, state), rng)
        if not action.is_detect:
            policy = PlannerPolicy(PLANNERS[name](config))
            decision = policy.decide(robot_view(game, state, action), random.Random(0))
            counts.append(int(decision.info["n_sims"]))
        state = resolve_turn(game, state, action, 0).after
    return (f"planner={name} budget_ms={budget_s * 1e3:.0f} "
            f"median_sims={statistics.median(counts):.0f} min_sims={min(counts)}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="a run of under a minute")
    args = parser.parse_args()
    if args.quick:
        plan = {100: (SIM_MAPS, [0], USERS[1:2]), 500: (["MAP4", "MAP12"], [0], USERS[1:2])}
        decisions = 10
    else:
        plan = {100: (SIM_MAPS, [0, 2, 4], USERS), 500: (SIM_MAPS, [0, 2, 4], USERS)}
        decisions = 20
    for name in PLANNERS:
        for sims, (maps, seeds, users) in plan.items():
            print(measure(name, sims, maps, seeds, users), flush=True)
    for name in PLANNERS:
        print(budget(name, decisions), flush=True)


if __name__ == "__main__":
    main()
