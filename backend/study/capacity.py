"""How many participants of a study the decision workers can serve at once, on time.

A participant's turn costs the server one robot decision. ``measure_costs`` times real
decisions of every condition of a study (each a seeded simulated round played through the same
``compute_decision`` the workers run), and ``capacity`` turns those costs into the number of
participants who can play at once while every answer still comes within the study's response
deadline:

* each participant proposes a move every ``think_time_s + deadline_s`` seconds (they read the
  robot's answer, which is held to the deadline, then think);
* the workers are kept below ``max_utilisation`` (0.7) of their time, so a burst of moves
  queues for tens of milliseconds, not seconds;
* the slowest decision (95th percentile) plus the mean wait in the queue (an M/D/c
  approximation) must fit within the deadline plus ``grace_s`` (0.25 s).

The conditions a participant meets are all counterbalanced, so at any moment many participants
may be in the most expensive one: the costliest condition decides. The stated figure is for
this machine as measured at start-up; ``bench/load.py`` checks it under load.
"""

from __future__ import annotations

import math
import random
import statistics
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace

from backend.domain import Game, resolve_turn
from backend.domain.views import human_view
from backend.humans import BetaSpec, StaticHuman
from backend.study.config import ConditionConfig, StudyConfig
from backend.study.decisions import DecisionRequest, compute_decision, grid_for
from backend.study.game import turn_seed

MAX_UTILISATION = 0.7
GRACE_S = 0.25
DEFAULT_DEADLINE_S = 1.0


@dataclass(frozen=True)
class ConditionCost:
    """What one condition's decisions cost on this machine (wall-clock, one core)."""

    condition: str
    policy: str
    decisions: int
    mean_ms: float
    p95_ms: float


@dataclass(frozen=True)
class CapacityReport:
    study: str
    workers: int
    deadline_s: float
    think_time_s: float
    costs: tuple[ConditionCost, ...]
    participants: int  # how many can play at once within the deadline

    @property
    def slowest(self) -> ConditionCost:
        return max(self.costs, key=lambda c: c.mean_ms)

    def lines(self) -> list[str]:
        out = [f"study={self.study} workers={self.workers} deadline_s={self.deadline_s:.2f} "
               f"think_time_s={self.think_time_s:.1f} capacity={self.participants}"]
        out += [f"  condition={c.condition} policy={c.policy} decisions={c.decisions} "
                f"mean_ms={c.mean_ms:.1f} p95_ms={c.p95_ms:.1f}" for c in self.costs]
        return out


def deadline_of(config: StudyConfig) -> float:
    """The common answer time of a study: the longest ``min_decision_time_s`` of its
    conditions (every condition should name the same one), else 1 s."""
    holds = [c.min_decision_time_s for c in _conditions(config) if c.min_decision_time_s]
    return float(max(holds)) if holds else DEFAULT_DEADLINE_S


def measure_costs(config: StudyConfig, *, turns: int = 40, seed: int = 0) -> list[ConditionCost]:
    """Time ``turns`` decisions of every condition (demo, practice and main), each from a
    seeded round of a simulated participant (psi 0.7, compliance Beta(75, 25)) on the
    condition's first map, restarted when it ends."""
    costs = []
    for condition, map_name in _conditions_with_maps(config):
        settings = condition.model_dump(mode="json")
        rules = asdict(config.round_params())
        grid = grid_for(map_name)
        game = Game(grid, config.round_params())
        rng = random.Random(seed)
        human = StaticHuman(0.7, BetaSpec(75, 25))
        state = game.initial_state()
        policy_state: dict[str, object] = {}
        seconds: list[float] = []
        for turn in range(turns):
            if state.done:
                state, policy_state = game.initial_state(), {}
                human.reset()
            proposal = human.act(human_view(game, state), rng)
            request = DecisionRequest(settings=settings, map_name=map_name, rules=rules,
                                      world=tuple(state), human_action=int(proposal),
                                      policy_state=policy_state, seed=turn_seed(seed, turn))
            started = time.perf_counter()
            decision = compute_decision(request)
            seconds.append(time.perf_counter() - started)
            policy_state = decision.policy_state
            state = resolve_turn(game, state, int(proposal), decision.action).after
        costs.append(ConditionCost(condition.id, condition.policy, len(seconds),
                                   1e3 * statistics.fmean(seconds), 1e3 * _p95(seconds)))
    return costs


def capacity(config: StudyConfig, costs: Sequence[ConditionCost], *, workers: int,
             think_time_s: float | None = None) -> CapacityReport:
    """The participants ``workers`` decision workers serve at once within the deadline."""
    deadline = deadline_of(config)
    think = config.capacity.think_time_s if think_time_s is None else think_time_s
    mean_s = max(c.mean_ms for c in costs) / 1e3
    p95_s = max(c.p95_ms for c in costs) / 1e3
    n = _participants(max(workers, 1), mean_s, p95_s, deadline, think)
    return CapacityReport(config.slug, workers, deadline, think, tuple(costs), n)


def stated_capacity(config: StudyConfig, *, workers: int, turns: int = 40) -> CapacityReport:
    """Measure and state: what start-up, ``validate-config`` and ``capacity`` print. A
    ``max_concurrent`` set in the config replaces the measured figure (costs still shown)."""
    report = capacity(config, measure_costs(config, turns=turns), workers=workers)
    fixed = config.capacity.max_concurrent
    return report if fixed == "auto" else replace(report, participants=int(fixed))


def _participants(workers: int, mean_s: float, p95_s: float, deadline: float,
                  think: float) -> int:
    if p95_s > deadline + GRACE_S:
        return 0  # even an idle worker answers late: the budget does not fit the deadline
    per_participant = mean_s / (think + deadline)  # worker-seconds per second
    n = 0
    while True:
        load = (n + 1) * per_participant / workers
        if load > MAX_UTILISATION + 1e-9 or p95_s + _mean_wait(load, mean_s, workers) \
                > deadline + GRACE_S:
            return n
        n += 1
        if n >= 100_000:
            return n


def _mean_wait(load: float, service_s: float, workers: int) -> float:
    """Mean queueing delay for ``workers`` servers at utilisation ``load`` with fixed
    service times: Erlang C's M/M/c wait, halved for deterministic service (M/D/c)."""
    if load >= 1:
        return math.inf
    a = load * workers
    terms = sum(a**k / math.factorial(k) for k in range(workers))
    last = a**workers / math.factorial(workers) / (1 - load)
    p_wait = last / (terms + last)
    return 0.5 * p_wait * service_s / (workers * (1 - load))


def _p95(values: Sequence[float]) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, math.ceil(0.95 * len(ordered)) - 1)]


def _conditions(config: StudyConfig) -> list[ConditionConfig]:
    return [condition for condition, _ in _conditions_with_maps(config)]


def _conditions_with_maps(config: StudyConfig) -> list[tuple[ConditionConfig, str]]:
    """Every condition a participant meets, each once, with a map it is played on."""
    seen: dict[str, tuple[ConditionConfig, str]] = {}
    for warmup in ([config.demo] if config.demo else []) + list(config.practice):
        condition = config.resolve_condition(warmup.condition)
        seen.setdefault(condition.id, (condition, warmup.map))
    for condition in config.conditions:
        seen.setdefault(condition.id, (condition, config.maps.pool[0]))
    return list(seen.values())
