"""Competence benchmark: does each robot get the team to the goal, and how does it behave?

Usage: python bench/competence.py [--quick] [--episodes N] [--sims N] [--jobs N]
                                  [--map-set paper|generated|study] [--map-seed S]
                                  [--min-true-path L]

Every policy plays the same seeded static users (expertise psi 0.7, compliance Beta(75, 25))
on each of the paper's five simulation maps (``--map-set paper``, the default) or on five maps
from ``generate_map_set(5, seed=S)`` with the generator's defaults (``--map-set generated``,
named GEN0..GEN4, S from ``--map-seed``, default 2027), or on five maps as a study's
``maps.generate`` draws them by default (``--map-set study``: the winding-route generator with
the paper's counts), at 100 simulations per decision for the
planners, under the paper's intervention rules. With ``--min-true-path L`` the generated set
keeps only draws whose true shortest path has at least L moves (``map_difficulty.py``'s
emulation of a generator option that does not exist yet). One line per policy and map:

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
from functools import cache

from map_difficulty import long_path_maps  # bench/ is on sys.path when run as a script

from backend.domain import RobotAction, RoundParams, generate_map_set
from backend.domain.grid import GridMap
from backend.domain.rules import Game
from backend.episodes import RoundResult, play_round
from backend.humans import BetaSpec, StaticHuman
from backend.map_library import load_maps
from backend.planning.pomcp import PlannerConfig
from backend.planning.team_model import off_robot_path
from backend.policies.base import RobotPolicy
from backend.policies.heuristic import HeuristicPolicy
from backend.policies.planner import (
    PlannerPolicy,
    adversarial_bayes_pomcp,
    bayes_pomcp,
    oracle,
    pomcp,
)
from backend.study.definitions.sections import GeneratedMapsConfig

SIM_MAPS = ("MAP4", "MAP5", "MAP7", "MAP10", "MAP12")
POLICIES = ("bayes_pomcp", "adv_bayes_pomcp", "pomcp", "heuristic_interrupt",
            "heuristic_take_control", "oracle")
COMPLIANCE = (75, 25)
MAP_SETS = ("paper", "generated", "study")
GENERATED_MAPS = 5
DEFAULT_MAP_SEED = 2027


@cache
def map_set(kind: str, seed: int, min_true_path: int = 0) -> dict[str, GridMap]:
    """The maps of one set by name, in play order. Rebuilt (once per process) from the set's
    name, seed and path bound alone, so worker processes see the same maps as the parent."""
    if kind == "paper":
        library = load_maps()
        return {name: library[name] for name in SIM_MAPS}
    if kind == "study":  # what a study's maps.generate plays, by default
        options = GeneratedMapsConfig().generator_options()
        grids = generate_map_set(GENERATED_MAPS, seed=seed, **options)
    elif min_true_path:
        grids, _ = long_path_maps(GENERATED_MAPS, seed, min_true_path, {})
    else:
        grids = generate_map_set(GENERATED_MAPS, seed=seed)
    return {grid.name: grid for grid in grids}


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
    falls_per_round: float = 0.0
    steering_share: float = 0.0  # answers equal to the steering rule's, where one could act

    def __str__(self) -> str:
        return (f"planner={self.planner} map={self.map_name} episodes={self.episodes} "
                f"goal_rate={self.goal_rate:.3f} "
                f"interventions_per_turn={self.interventions_per_turn:.3f} "
                f"max_repeat_interventions={self.max_repeat} "
                f"mean_team_reward={self.reward:.2f} "
                f"falls_per_round={self.falls_per_round:.2f} "
                f"steering_share={self.steering_share:.3f}")


@dataclass(frozen=True)
class Job:
    """One policy on one map; names only, since it travels to another process."""

    planner: str
    map_set: str
    map_seed: int
    map_name: str
    episodes: int
    sims: int
    min_true_path: int = 0


def steering_answers(result: RoundResult, game: Game) -> tuple[int, int]:
    """(answers equal to the steering rule's, turns on which the robot could intervene): the
    rule takes control when the move leaves the robot's shortest path, else lets it through."""
    same = total = 0
    for record in result.steps:
        outcome = record.outcome
        if not game.can_intervene(outcome.before) or outcome.human_action.is_detect:
            continue
        total += 1
        steers = off_robot_path(game, outcome.before, int(outcome.human_action))
        chosen = outcome.robot_action
        same += chosen.kind is RobotAction.TAKE_CONTROL.kind if steers else not chosen.intervenes
    return same, total


def measure(job: Job) -> Line:
    name, map_name, episodes, sims = job.planner, job.map_name, job.episodes, job.sims
    maps = map_set(job.map_set, job.map_seed, job.min_true_path)
    grid = maps[map_name]
    map_index = list(maps).index(map_name)
    results = []
    for seed in range(episodes):
        user = StaticHuman(0.7, BetaSpec(*COMPLIANCE))
        # the episode seed depends only on the map's place in its set and the seed: every
        # policy meets the same users (on the paper set, the seeds used before map sets)
        rng = random.Random(seed * 1009 + map_index)
        results.append(play_round(grid, user, build(name, grid, sims), RoundParams(), rng))
    turns = sum(len(r.steps) for r in results)
    game = Game(grid, RoundParams())
    steering = [steering_answers(r, game) for r in results]
    return Line(name, map_name, episodes,
                goal_rate=sum(r.reached_goal for r in results) / episodes,
                interventions_per_turn=sum(r.interventions for r in results) / turns,
                max_repeat=max(max_repeat_interventions(r) for r in results),
                reward=statistics.fmean(r.score for r in results),
                falls_per_round=statistics.fmean(r.falls for r in results),
                steering_share=sum(s for s, _ in steering) / max(1, sum(t for _, t in steering)))


def targets(lines: Sequence[Line]) -> list[str]:
    """Issue 14's targets, each judged on the figures just printed."""
    by = {(line.planner, line.map_name): line for line in lines}
    out = []
    for map_name in dict.fromkeys(line.map_name for line in lines):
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
    parser.add_argument("--map-set", choices=MAP_SETS, default="paper",
                        help="the paper's simulation maps or 5 generated maps")
    parser.add_argument("--map-seed", type=int, default=DEFAULT_MAP_SEED,
                        help="generate_map_set seed for --map-set generated")
    parser.add_argument("--min-true-path", type=int, default=0, metavar="L",
                        help="--map-set generated: only maps whose true shortest path is >= L")
    args = parser.parse_args()
    if args.min_true_path and args.map_set != "generated":
        parser.error("--min-true-path needs --map-set generated")
    episodes = args.episodes or (20 if args.quick else 40)
    names = list(map_set(args.map_set, args.map_seed, args.min_true_path))
    jobs = [Job(name, args.map_set, args.map_seed, m, episodes, args.sims, args.min_true_path)
            for name in POLICIES for m in names]
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        lines = list(pool.map(measure, jobs))
    for line in lines:
        print(line, flush=True)
    for target in targets(lines):
        print(target)


if __name__ == "__main__":
    main()
