"""Competence benchmark: does each robot get the team to the goal, and how does it behave?

Usage: python bench/competence.py [--quick] [--episodes N] [--sims N] [--jobs N]

Every policy plays the same seeded static users (expertise psi 0.7, compliance Beta(75, 25))
on each of the paper's five simulation maps, at 100 simulations per decision for the planners,
under the paper's intervention rules. One line per policy and map:

  planner=<name> map=<MAP> episodes=<n> goal_rate=<float> interventions_per_turn=<float>
  max_repeat_interventions=<int> mean_team_reward=<float>            (all on one line)

``max_repeat_interventions`` is the longest run of turns on which the robot intervened on the
same proposal (the same move from the same cell) as on the turn before: a robot that blocks a
persistent human scores high. ``oracle`` plans on the true map and knows the user's
compliance: the upper bound. Then one line per target of issue 14, with ``met=yes|no``.
``--quick`` (under 3 minutes on this 2-core machine) plays 20 episodes per policy and map
(with 6, one failed episode already reads as a goal rate of 0.83, below the 0.9 target).
"""

from __future__ import annotations

import argparse
import random
import statistics
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

from backend.domain import RobotAction, RoundParams
from backend.domain.grid import GridMap
from backend.episodes import RoundResult, play_round
from backend.humans import BetaSpec, StaticHuman
from backend.map_library import load_maps
from backend.planning.pomcp import PlannerConfig
from backend.policies.base import RobotPolicy
from backend.policies.heuristic import HeuristicPolicy
from backend.policies.planner import (
    PlannerPolicy,
    adversarial_bayes_pomcp,
    bayes_pomcp,
    oracle,
    pomcp,
)

SIM_MAPS = ("MAP4", "MAP5", "MAP7", "MAP10", "MAP12")
POLICIES = ("bayes_pomcp", "adv_bayes_pomcp", "pomcp", "heuristic_interrupt",
            "heuristic_take_control", "oracle")
COMPLIANCE = (75, 25)


def build(name: str, grid: GridMap, sims: int) -> RobotPolicy:
    search = PlannerConfig(n_sims=sims)
    makers: dict[str, Callable[[], RobotPolicy]] = {
        "bayes_pomcp": lambda: PlannerPolicy(bayes_pomcp(search)),
        "adv_bayes_pomcp": lambda: PlannerPolicy(adversarial_bayes_pomcp(search)),
        "pomcp": lambda: PlannerPolicy(pomcp(search)),
        "heuristic_interrupt": lambda: HeuristicPolicy(RobotAction.INTERRUPT_EXPLAIN),
        "heuristic_take_control": lambda: HeuristicPolicy(RobotAction.TAKE_CONTROL_EXPLAIN),
        "oracle": lambda: oracle(grid, COMPLIANCE, search),
    }
    return makers[name]()


def max_repeat_interventions(result: RoundResult) -> int:
    """The longest run of interventions on the same proposal as the turn before."""
    longest = run = 0
    previous: tuple[int, int] | None = None
    for record in result.steps:
        outcome = record.outcome
        proposal = (outcome.pos_before, int(outcome.human_action))
        if outcome.effective_robot_action.intervenes:
            run = run + 1 if proposal == previous else 1
            previous = proposal
        else:
            run, previous = 0, None
        longest = max(longest, run)
    return longest


@dataclass(frozen=True)
class Line:
    planner: str
    map_name: str
    episodes: int
    goal_rate: float
    interventions_per_turn: float
    max_repeat: int
    reward: float

    def __str__(self) -> str:
        return (f"planner={self.planner} map={self.map_name} episodes={self.episodes} "
                f"goal_rate={self.goal_rate:.3f} "
                f"interventions_per_turn={self.interventions_per_turn:.3f} "
                f"max_repeat_interventions={self.max_repeat} "
                f"mean_team_reward={self.reward:.2f}")


def measure(job: tuple[str, str, int, int]) -> Line:
    name, map_name, episodes, sims = job
    grid = load_maps()[map_name]
    results = []
    for seed in range(episodes):
        user = StaticHuman(0.7, BetaSpec(*COMPLIANCE))
        # the episode seed depends only on map and seed: every policy meets the same users
        rng = random.Random(seed * 1009 + SIM_MAPS.index(map_name))
        results.append(play_round(grid, user, build(name, grid, sims), RoundParams(), rng))
    turns = sum(len(r.steps) for r in results)
    return Line(name, map_name, episodes,
                goal_rate=sum(r.reached_goal for r in results) / episodes,
                interventions_per_turn=sum(r.interventions for r in results) / turns,
                max_repeat=max(max_repeat_interventions(r) for r in results),
                reward=statistics.fmean(r.score for r in results))


def targets(lines: Sequence[Line]) -> list[str]:
    """Issue 14's targets, each judged on the figures just printed."""
    by = {(line.planner, line.map_name): line for line in lines}
    out = []
    for map_name in SIM_MAPS:
        bayes, ora = by[("bayes_pomcp", map_name)], by[("oracle", map_name)]
        need = 0.9 if ora.goal_rate >= 0.9 else 0.95 * ora.goal_rate
        out.append(f"target=bayes_goal_rate map={map_name} value={bayes.goal_rate:.3f} "
                   f"need>={need:.3f} met={'yes' if bayes.goal_rate >= need else 'no'}")
        best_heuristic = max(by[(h, map_name)].reward for h in POLICIES if h.startswith("heu"))
        worst_heuristic = min(by[(h, map_name)].reward for h in POLICIES if h.startswith("heu"))
        ok = bayes.reward > best_heuristic
        out.append(f"target=bayes_reward_above_heuristics map={map_name} "
                   f"value={bayes.reward:.2f} need>{best_heuristic:.2f} "
                   f"met={'yes' if ok else 'no'}")
        adv = by[("adv_bayes_pomcp", map_name)].reward
        out.append(f"target=adv_reward_below_heuristics map={map_name} value={adv:.2f} "
                   f"need<{worst_heuristic:.2f} met={'yes' if adv < worst_heuristic else 'no'}")
    worst = max(line.max_repeat for line in lines)
    out.append(f"target=max_repeat_interventions value={worst} need<=1 "
               f"met={'yes' if worst <= 1 else 'no'}")
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="20 episodes per policy and map")
    parser.add_argument("--episodes", type=int, default=None, help="episodes per policy and map")
    parser.add_argument("--sims", type=int, default=100, help="simulations per decision")
    parser.add_argument("--jobs", type=int, default=2, help="worker processes")
    args = parser.parse_args()
    episodes = args.episodes or (20 if args.quick else 40)
    jobs = [(name, m, episodes, args.sims) for name in POLICIES for m in SIM_MAPS]
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        lines = list(pool.map(measure, jobs))
    for line in lines:
        print(line, flush=True)
    for line in targets(lines):
        print(line)


if __name__ == "__main__":
    main()
