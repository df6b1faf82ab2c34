"""Competence benchmark: does each robot get the team to the goal, and how does it behave?

Usage: python bench/competence.py [--quick] [--episodes N] [--sims N[,N...]] [--jobs N]
                                  [--map-set paper|paper13|generated|study] [--map-seed S]
                                  [--min-true-path L] [--population SPEC ...|wide]
                                  [--policies NAME ...]

Issue 27's wider bench is ``--map-set paper13`` (MAP1..MAP13) and ``--map-set study
--map-seed 2027`` and ``2028`` (generated study maps, planned with the generator's prior as the
study server does), each with ``--population wide`` (psi 0.5, 0.7, 0.9 x compliance Beta(25,75),
Beta(50,50), Beta(75,25), and the three dynamic presets); ``--sims 100,300,1000,3000`` reruns
the planners at each count. Lines also print falls per round, the share of answers equal to
the steering rule's, the simulation count and the population.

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
from typing import Any

from map_difficulty import long_path_maps  # bench/ is on sys.path when run as a script

from backend.domain import RobotAction, RoundParams, generate_map_set
from backend.domain.grid import GridMap
from backend.domain.rules import Game
from backend.episodes import RoundResult, play_round
from backend.humans import parse_human
from backend.map_library import load_maps
from backend.planning.map_tilt import STUDY_TILT
from backend.planning.pomcp import PlannerConfig
from backend.planning.team_model import off_robot_path
from backend.planning.worlds import STUDY_PRIOR
from backend.policies.base import NoAssistPolicy, RobotPolicy
from backend.policies.heuristic import HeuristicPolicy
from backend.policies.planner import (
    PlannerPolicy,
    adversarial_bayes_pomcp,
    bayes_pomcp,
    oracle,
    pomcp,
)
from backend.simulate.claim import oracle_counts
from backend.study.definitions.sections import GeneratedMapsConfig

SIM_MAPS = ("MAP4", "MAP5", "MAP7", "MAP10", "MAP12")
POLICIES = ("bayes_pomcp", "adv_bayes_pomcp", "pomcp", "heuristic_interrupt",
            "heuristic_take_control", "oracle")
ALL_POLICIES = (*POLICIES, "no_assist")
HEURISTICS = ("heuristic_interrupt", "heuristic_take_control")
PLANNERS = ("bayes_pomcp", "adv_bayes_pomcp", "pomcp", "oracle")  # rerun at every --sims
COMPLIANCE = (75, 25)
MAP_SETS = ("paper", "paper13", "generated", "study")
STUDY_MAPS = tuple(f"MAP{i}" for i in range(1, 14))
DEFAULT_POPULATION = "static:psi=0.7,theta=beta(75,25)"
# issue 27's wider bench: psi 0.5, 0.7, 0.9 crossed with compliance means 0.25, 0.5, 0.75
WIDE_POPULATIONS = tuple(f"static:psi={psi},theta=beta({round(100 * m)},{round(100 - 100 * m)})"
                         for psi in (0.5, 0.7, 0.9) for m in (0.25, 0.5, 0.75)) + tuple(
    f"dynamic:psi=0.7,rule={rule}"
    for rule in ("dislikes_take_control", "likes_explanations", "outcome_driven"))
GENERATED_MAPS = 5
DEFAULT_MAP_SEED = 2027


@cache
def map_set(kind: str, seed: int, min_true_path: int = 0) -> dict[str, GridMap]:
    """The maps of one set by name, in play order. Rebuilt (once per process) from the set's
    name, seed and path bound alone, so worker processes see the same maps as the parent."""
    if kind in ("paper", "paper13"):
        library = load_maps()
        return {name: library[name] for name in (SIM_MAPS if kind == "paper" else STUDY_MAPS)}
    if kind == "study":  # what a study's maps.generate plays, by default
        options = GeneratedMapsConfig().generator_options()
        grids = generate_map_set(GENERATED_MAPS, seed=seed, **options)
    elif min_true_path:
        grids, _ = long_path_maps(GENERATED_MAPS, seed, min_true_path, {})
    else:
        grids = generate_map_set(GENERATED_MAPS, seed=seed)
    return {grid.name: grid for grid in grids}


def build(name: str, grid: GridMap, sims: int,
          compliance: tuple[int, ...] = COMPLIANCE, generated: bool = False) -> RobotPolicy:
    """One robot; ``generated`` plans a generated map with the generator's prior, as the
    study server does."""
    search = PlannerConfig(n_sims=sims)
    study: dict[str, Any] = {"map_prior": STUDY_PRIOR, "map_tilt": STUDY_TILT} if generated \
        else {}
    makers: dict[str, Callable[[], RobotPolicy]] = {
        "bayes_pomcp": lambda: PlannerPolicy(bayes_pomcp(search, **study)),
        "adv_bayes_pomcp": lambda: PlannerPolicy(adversarial_bayes_pomcp(search, **study)),
        "pomcp": lambda: PlannerPolicy(pomcp(search, **study)),
        "heuristic_interrupt": lambda: HeuristicPolicy(RobotAction.INTERRUPT_EXPLAIN),
        "heuristic_take_control": lambda: HeuristicPolicy(RobotAction.TAKE_CONTROL_EXPLAIN),
        "no_assist": NoAssistPolicy,
        "oracle": lambda: oracle(grid, compliance, search),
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
    population: str = DEFAULT_POPULATION
    sims: int = 100

    def __str__(self) -> str:
        return (f"planner={self.planner} map={self.map_name} episodes={self.episodes} "
                f"goal_rate={self.goal_rate:.3f} "
                f"interventions_per_turn={self.interventions_per_turn:.3f} "
                f"max_repeat_interventions={self.max_repeat} "
                f"mean_team_reward={self.reward:.2f} "
                f"falls_per_round={self.falls_per_round:.2f} "
                f"steering_share={self.steering_share:.3f} sims={self.sims} "
                f"population={self.population}")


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
    population: str = DEFAULT_POPULATION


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
    factory = parse_human(job.population)
    compliance = oracle_counts(factory)
    generated = job.map_set in ("generated", "study")
    for seed in range(episodes):
        user = factory(grid)
        # the episode seed depends only on the map's place in its set and the seed: every
        # policy meets the same users (on the paper set, the seeds used before map sets)
        rng = random.Random(seed * 1009 + map_index)
        robot = build(name, grid, sims, compliance, generated)
        results.append(play_round(grid, user, robot, RoundParams(), rng))
    turns = sum(len(r.steps) for r in results)
    game = Game(grid, RoundParams())
    steering = [steering_answers(r, game) for r in results]
    return Line(name, map_name, episodes, population=job.population, sims=sims,
                goal_rate=sum(r.reached_goal for r in results) / episodes,
                interventions_per_turn=sum(r.interventions for r in results) / turns,
                max_repeat=max(max_repeat_interventions(r) for r in results),
                reward=statistics.fmean(r.score for r in results),
                falls_per_round=statistics.fmean(r.falls for r in results),
                steering_share=sum(s for s, _ in steering) / max(1, sum(t for _, t in steering)))


def targets(lines: Sequence[Line]) -> list[str]:
    """Issue 14's targets and issue 27's, each judged on the figures just printed, per
    population, simulation count and map: Bayes-POMCP's goal rate >= 0.9 where the oracle's
    is >= 0.95 (else >= 95 % of the oracle's), its reward above both heuristics' (and
    no-assist's, when it ran), the adversary's below both heuristics'."""
    by = {(line.planner, line.map_name, line.population, line.sims): line for line in lines}
    out = []
    groups = dict.fromkeys((line.map_name, line.population, line.sims) for line in lines)
    for map_name, population, sims in groups:
        def get(planner: str) -> Line | None:
            return by.get((planner, map_name, population, sims))  # noqa: B023
        where = f"map={map_name} sims={sims} population={population}"
        bayes, ora = get("bayes_pomcp"), get("oracle")
        if bayes is None:
            continue
        if ora is not None:
            need = 0.9 if ora.goal_rate >= 0.95 else 0.95 * ora.goal_rate
            out.append(f"target=bayes_goal_rate {where} value={bayes.goal_rate:.3f} "
                       f"need>={need:.3f} met={'yes' if bayes.goal_rate >= need else 'no'}")
        others = [line for h in (*HEURISTICS, "no_assist") if (line := get(h)) is not None]
        if others:
            best = max(line.reward for line in others)
            out.append(f"target=bayes_reward_above_baselines {where} value={bayes.reward:.2f} "
                       f"need>{best:.2f} met={'yes' if bayes.reward > best else 'no'}")
        heuristics = [line for h in HEURISTICS if (line := get(h)) is not None]
        adv = get("adv_bayes_pomcp")
        if adv is not None and heuristics:
            worst = min(line.reward for line in heuristics)
            out.append(f"target=adv_reward_below_heuristics {where} value={adv.reward:.2f} "
                       f"need<{worst:.2f} met={'yes' if adv.reward < worst else 'no'}")
            fewest = min(line.falls_per_round for line in [*heuristics, adv])
            out.append(f"target=bayes_falls_below_heuristics_and_adversary {where} "
                       f"value={bayes.falls_per_round:.2f} need<{fewest:.2f} "
                       f"met={'yes' if bayes.falls_per_round < fewest else 'no'}")
    worst_repeat = max(line.max_repeat for line in lines)
    out.append(f"target=max_repeat_interventions value={worst_repeat} need<=1 "
               f"met={'yes' if worst_repeat <= 1 else 'no'}")
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="20 episodes per policy and map")
    parser.add_argument("--episodes", type=int, default=None, help="episodes per policy and map")
    parser.add_argument("--sims", default="100",
                        help="simulations per decision, or a comma list (100,300,1000,3000)")
    parser.add_argument("--jobs", type=int, default=2, help="worker processes")
    parser.add_argument("--map-set", choices=MAP_SETS, default="paper",
                        help="the paper's 5 simulation maps, its 13 study maps (paper13), or 5 "
                             "generated maps")
    parser.add_argument("--map-seed", type=int, default=DEFAULT_MAP_SEED,
                        help="generate_map_set seed for --map-set generated/study")
    parser.add_argument("--min-true-path", type=int, default=0, metavar="L",
                        help="--map-set generated: only maps whose true shortest path is >= L")
    parser.add_argument("--population", nargs="*", default=[DEFAULT_POPULATION],
                        help="simulated-human specs (backend.humans.population); 'wide' is "
                             "issue 27's grid of psi x compliance plus the dynamic presets")
    parser.add_argument("--policies", nargs="*", default=list(POLICIES), choices=ALL_POLICIES)
    args = parser.parse_args()
    if args.min_true_path and args.map_set != "generated":
        parser.error("--min-true-path needs --map-set generated")
    try:
        sims = [int(n) for n in str(args.sims).split(",")]
    except ValueError:
        parser.error("--sims takes a number or a comma list of numbers")
    if min(sims) < 1:
        parser.error("--sims must be at least 1")
    populations = [p for spec in args.population
                   for p in (WIDE_POPULATIONS if spec == "wide" else (spec,))]
    for spec in populations:
        try:
            parse_human(spec)
        except ValueError as error:
            parser.error(f"--population {spec!r}: {error}")
    episodes = args.episodes or (20 if args.quick else 40)
    names = list(map_set(args.map_set, args.map_seed, args.min_true_path))
    jobs = [Job(name, args.map_set, args.map_seed, m, episodes, n, args.min_true_path, pop)
            for pop in populations for n in sims for name in args.policies for m in names
            if n == sims[0] or name in PLANNERS]
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        lines = list(pool.map(measure, jobs))
    for line in lines:
        print(line, flush=True)
    for target in targets(lines):
        print(target)


if __name__ == "__main__":
    main()
