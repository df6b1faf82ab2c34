"""What the simulation study runs: agents, simulated-human populations, episodes and seeds.

After the paper's "Simulation Experiments" and its Supplementary "Simulated Human Experiments"
and "Computational Analysis". An ``EpisodeSpec`` is small and picklable so a worker process can
rebuild everything from it; ``play_episode`` turns one into one CSV row.

Seeding: an episode's generator is seeded from (seed, map, population, user) only, never from
the agent, so every agent meets the same simulated-human randomness (``play_round`` already
splits the human's and the robot's streams).
"""

from __future__ import annotations

import functools
import random
import statistics
import zlib
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

from backend.domain.actions import RobotAction
from backend.domain.grid import GridMap
from backend.domain.rules import RoundParams
from backend.episodes.runner import play_round
from backend.humans.compliance import BetaSpec
from backend.humans.population import HumanFactory, parse_human
from backend.map_library import load_maps
from backend.planning.pomcp import PlannerConfig
from backend.policies.base import NoAssistPolicy, RobotPolicy
from backend.policies.heuristic import HeuristicPolicy
from backend.policies.planner import (
    PlannerPolicy,
    PlannerPolicyConfig,
    adversarial_bayes_pomcp,
    bayes_pomcp,
    pomcp,
)

# --- agents --------------------------------------------------------------------------------
PlannerFactory = Callable[[PlannerConfig, str, str], PlannerPolicyConfig]

PLANNERS: dict[str, PlannerFactory] = {
    "bayes_pomcp": lambda s, k, r: bayes_pomcp(s, world_model=k, rollout=r),
    "adv_bayes_pomcp": lambda s, k, r: adversarial_bayes_pomcp(s, world_model=k, rollout=r),
    "pomcp": lambda s, k, r: pomcp(s, world_model=k, rollout=r),
    "pomcp_random_walk": lambda s, k, r: pomcp(s, random_walk_human=True, world_model=k,
                                               rollout=r, name="pomcp_random_walk"),
}
HEURISTICS: dict[str, RobotAction] = {
    "heuristic_interrupt": RobotAction.INTERRUPT,
    "heuristic_take_control": RobotAction.TAKE_CONTROL,
    "heuristic_interrupt_explain": RobotAction.INTERRUPT_EXPLAIN,
    "heuristic_take_control_explain": RobotAction.TAKE_CONTROL_EXPLAIN,
}
AGENTS: tuple[str, ...] = (*PLANNERS, "no_assist", *HEURISTICS)
DEFAULT_AGENTS = ("bayes_pomcp", "pomcp", "heuristic_interrupt", "heuristic_take_control")
DEFAULT_MAPS = ("MAP4", "MAP5", "MAP7", "MAP10", "MAP12")
DEFAULT_SEEDS = (0, 2, 4)
WORLD_MODELS = ("belief", "robot_map", "true_map")
DEFAULT_ROLLOUT = PlannerPolicyConfig().rollout


def is_planner(agent: str) -> bool:
    return agent in PLANNERS


def build_policy(agent: str, grid: GridMap, n_sims: int, world_model: str,
                 rollout: str = DEFAULT_ROLLOUT) -> RobotPolicy:
    if agent in PLANNERS:
        config = PLANNERS[agent](PlannerConfig(n_sims=n_sims), world_model, rollout)
        return PlannerPolicy(config, true_map=grid if world_model == "true_map" else None)
    if agent in HEURISTICS:
        return HeuristicPolicy(HEURISTICS[agent])
    if agent == "no_assist":
        return NoAssistPolicy()
    raise ValueError(f"unknown agent {agent!r}; valid agents: {', '.join(AGENTS)}")


# --- simulated humans ----------------------------------------------------------------------
def _static(psi: float, a: float, b: float) -> str:
    return f"static:psi={psi:g},theta=beta({a:g},{b:g})"


def _complement(value: float) -> float:
    return round(1.0 - value, 10)  # psi = 1 - epsilon; 1 - 0.8 is 0.19999999999999996 in binary


EXPERTISE_EPSILONS = (0.2, 0.4, 0.6, 0.8)
COMPLIANCE_BETAS = ((20, 80), (40, 60), (60, 40), (80, 20))
DYNAMIC_RULES = ("dislikes_take_control", "likes_explanations", "outcome_driven")

# Each user is a ``parse_human`` spec, so the CSV's ``user`` column rebuilds the exact model.
POPULATIONS: dict[str, tuple[str, ...]] = {
    "expertise": tuple(_static(_complement(e), 75, 25) for e in EXPERTISE_EPSILONS),
    "compliance": tuple(_static(0.5, a, b) for a, b in COMPLIANCE_BETAS),
    "dynamic": tuple(f"dynamic:psi=0.7,theta=beta(50,50),rule={r}" for r in DYNAMIC_RULES),
}


@functools.cache
def human_factory(user: str) -> HumanFactory:
    return parse_human(user)


# --- episodes ------------------------------------------------------------------------------
KEY_COLUMNS = ("agent", "map", "seed", "population", "user", "n_sims", "max_steps",
               "world_model", "rollout")
RESULT_COLUMNS = ("episode_seed", "psi", "epsilon", "theta_a", "theta_b", "dynamic_rule",
                  "score", "reached_goal", "truncated", "steps_used", "falls", "detections",
                  "interventions", "compliance_rate", "decisions", "mean_decision_ms",
                  "median_decision_ms", "max_decision_ms")
COLUMNS = (*KEY_COLUMNS, *RESULT_COLUMNS)

Key = tuple[str, ...]


@dataclass(frozen=True)
class EpisodeSpec:
    agent: str
    map_name: str
    seed: int
    population: str
    user: str
    n_sims: int
    max_steps: int
    world_model: str
    rollout: str = DEFAULT_ROLLOUT

    def key(self) -> Key:
        """The CSV key, as strings exactly as written. Settings a non-planner ignores are
        blank, so changing --sims never reruns the heuristics."""
        planner = is_planner(self.agent)
        return (self.agent, self.map_name, str(self.seed), self.population, self.user,
                str(self.n_sims) if planner else "", str(self.max_steps),
                self.world_model if planner else "", self.rollout if planner else "")

    @property
    def episode_seed(self) -> int:
        return episode_seed(self.seed, self.map_name, self.population, self.user)


def episode_seed(seed: int, map_name: str, population: str, user: str) -> int:
    # crc32, not hash(): hash() of a str changes between processes (PYTHONHASHSEED)
    return zlib.crc32(f"{seed}|{map_name}|{population}|{user}".encode())


def episode_specs(
    agents: Sequence[str],
    maps: Sequence[str],
    seeds: Sequence[int],
    populations: Sequence[str],
    *,
    n_sims: int,
    max_steps: int,
    world_model: str,
    rollout: str = DEFAULT_ROLLOUT,
) -> list[EpisodeSpec]:
    """Every (agent, map, seed, user) episode, agents innermost so that a partial run already
    compares all agents on the same users. Duplicates (repeated arguments) appear once."""
    specs: dict[Key, EpisodeSpec] = {}
    for seed in seeds:
        for map_name in maps:
            for population in populations:
                for user in POPULATIONS[population]:
                    for agent in agents:
                        spec = EpisodeSpec(agent, map_name, seed, population, user, n_sims,
                                           max_steps, world_model, rollout)
                        specs.setdefault(spec.key(), spec)
    return list(specs.values())


# The Computational Analysis table: a 4x4 and an 8x8 map with their max_steps.
COMPUTE_MAPS = (("4x4", "SMALL1", 50), ("8x8", "MAP4", 100))
COMPUTE_AGENTS = ("bayes_pomcp", "pomcp")
COMPUTE_SIMS = (100, 500)
COMPUTE_POPULATION = "expertise"


def compute_specs(seeds: Iterable[int], sims: Iterable[int], world_model: str,
                  rollout: str = DEFAULT_ROLLOUT) -> list[EpisodeSpec]:
    seeds, sims = list(seeds), list(sims)
    specs: list[EpisodeSpec] = []
    for _, map_name, max_steps in COMPUTE_MAPS:
        for n in sims:
            specs += episode_specs(COMPUTE_AGENTS, [map_name], seeds, [COMPUTE_POPULATION],
                                   n_sims=n, max_steps=max_steps,
                                   world_model=world_model, rollout=rollout)
    return list({s.key(): s for s in specs}.values())


@functools.lru_cache(maxsize=1)
def all_maps() -> dict[str, GridMap]:
    """The shipped maps, read once per process (workers reuse them across episodes)."""
    return load_maps()


def play_episode(spec: EpisodeSpec) -> dict[str, str]:
    """Play one episode and return its CSV row (all values as strings)."""
    grid = all_maps()[spec.map_name]
    factory = human_factory(spec.user)
    human = factory.build(grid)
    robot = build_policy(spec.agent, grid, spec.n_sims, spec.world_model, spec.rollout)
    result = play_round(grid, human, robot, RoundParams(max_steps=spec.max_steps),
                        random.Random(spec.episode_seed))
    times_ms = [r.decision_seconds * 1000.0 for r in result.steps]
    beta = factory.compliance if isinstance(factory.compliance, BetaSpec) else None
    rate = result.compliance_rate
    values: dict[str, object] = {
        "episode_seed": spec.episode_seed,
        "psi": f"{factory.psi:g}",
        "epsilon": f"{_complement(factory.psi):g}",
        "theta_a": f"{beta.a:g}" if beta else "",
        "theta_b": f"{beta.b:g}" if beta else "",
        "dynamic_rule": factory.rules.name if factory.rules is not None else "",
        "score": f"{result.score:g}",
        "reached_goal": int(result.reached_goal),
        "truncated": int(result.truncated),
        "steps_used": result.steps_used,
        "falls": result.falls,
        "detections": result.detections,
        "interventions": result.interventions,
        "compliance_rate": "" if rate is None else f"{rate:.6g}",
        "decisions": len(times_ms),
        "mean_decision_ms": _ms(statistics.fmean(times_ms) if times_ms else None),
        "median_decision_ms": _ms(statistics.median(times_ms) if times_ms else None),
        "max_decision_ms": _ms(max(times_ms) if times_ms else None),
    }
    row = dict(zip(KEY_COLUMNS, spec.key(), strict=True))
    row.update({k: str(v) for k, v in values.items()})
    return row


def _ms(value: float | None) -> str:
    return "" if value is None else f"{value:.3f}"
