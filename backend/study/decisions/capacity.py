"""How many participants of a study the decision workers can serve at once, on time.

A participant's turn costs the server one robot decision. ``measure_costs`` times real
decisions of every condition of a study (each a seeded simulated round played through the same
``compute_decision`` the workers run), and ``capacity`` turns those costs into the number of
participants who can play at once while every answer still comes within the study's response
deadline:

* each participant proposes a move every ``think_time_s`` plus the answer time seconds (they
  wait for the robot's answer, held to ``min_decision_time_s`` where the study sets one, then
  think);
* the workers are kept below ``max_utilisation`` (0.7) of their time, so a burst of moves
  queues for tens of milliseconds, not seconds;
* the slowest decision (95th percentile) plus the mean wait in the queue (an M/D/c
  approximation) must fit within the deadline plus ``grace_s`` (0.25 s);
* the web process, which handles every move (``web_ms_per_move`` of its CPU each, a setting
  measured by ``bench/load.py``), stays below the same utilisation: with cheap robots it, not
  the decisions, is what limits a study.

The conditions a participant meets are all counterbalanced, so at any moment many participants
may be in the most expensive one: the costliest condition decides. The stated figure is for
this machine as measured at start-up; ``bench/load.py`` checks it under load.

With decisions on Celery workers, each worker measures its own decisions (``combined``): the
study's capacity is the sum of what the workers on each machine serve, so a worker on a slower
machine adds less, and one that leaves takes its share with it. Processes count only up to a
machine's cores, less one on the web server's machine: two workers on one 2-core machine
beside the web server are no faster than one (``bench/load.py --celery-workers 2`` showed
fallbacks when they were counted twice).
"""

from __future__ import annotations

import math
import os
import random
import socket
import statistics
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path

from backend.domain import Game, resolve_turn
from backend.domain.generator import generate_map
from backend.domain.grid import GridMap
from backend.domain.mapfile import format_map_text
from backend.domain.views import human_view
from backend.humans import BetaSpec, StaticHuman
from backend.study.decisions.engine import DecisionRequest, compute_decision, grid_for, turn_seed
from backend.study.definitions import ConditionConfig, StudyConfig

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
    # with decisions on Celery workers: what the workers on each machine add
    parts: tuple[MachineShare, ...] = ()
    # what the web server's own CPU allows (None: not bounded); ``participants`` includes it
    web_limit: int | None = None

    @property
    def slowest(self) -> ConditionCost:
        return max(self.costs, key=lambda c: c.mean_ms)

    def lines(self) -> list[str]:
        web = "" if self.web_limit is None else f" web_limit={self.web_limit}"
        out = [f"study={self.study} workers={self.workers} deadline_s={self.deadline_s:.2f} "
               f"think_time_s={self.think_time_s:.1f} capacity={self.participants}{web}"]
        out += [f"  condition={c.condition} policy={c.policy} decisions={c.decisions} "
                f"mean_ms={c.mean_ms:.1f} p95_ms={c.p95_ms:.1f}" for c in self.costs]
        out += [f"  machine workers={'+'.join(m.workers)} processes={m.processes} "
                f"cores={m.cores} counted={m.counted} capacity={m.participants}"
                for m in self.parts]
        return out


def hold_of(config: StudyConfig) -> float:
    """How long every answer is held at least (0: answered as soon as decided)."""
    holds = [c.min_decision_time_s for c in _conditions(config) if c.min_decision_time_s]
    return float(max(holds)) if holds else 0.0


def turn_period_s(config: StudyConfig, think_time_s: float, decision_s: float = 0.0) -> float:
    """How often one participant proposes a move: the answer (held, or as long as the
    decision takes), then the thinking."""
    return think_time_s + max(hold_of(config), decision_s)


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
    for condition, grid in _conditions_with_maps(config):
        settings = condition.model_dump(mode="json")
        rules = asdict(config.round_params())
        map_name, map_text = grid.name, format_map_text(grid)
        source = "generated" if map_name == GENERATED_SAMPLE else None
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
            request = DecisionRequest(settings=settings, map_name=map_name, map_text=map_text,
                                      rules=rules, map_source=source,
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
    n = _participants(max(workers, 1), mean_s, p95_s, deadline,
                      turn_period_s(config, think, mean_s))
    return CapacityReport(config.slug, workers, deadline, think, tuple(costs), n)


class CalibrationFailed(Exception):
    """A Celery worker did not measure a study's decisions (it left, or the broker is down)."""


@dataclass(frozen=True)
class WorkerMeasurement:
    """What one Celery worker measured on its machine."""

    name: str  # Celery's node name, e.g. decisions-12@lab-a
    processes: int
    machine: str  # the machine it runs on (see ``this_machine``)
    cores: int
    costs: tuple[ConditionCost, ...]


@dataclass(frozen=True)
class MachineShare:
    """What the workers on one machine add: their processes count up to its cores (one core
    kept for the web server when it runs there too)."""

    workers: tuple[str, ...]
    processes: int
    counted: int
    cores: int
    participants: int


def this_machine() -> tuple[str, int]:
    """(an id of the machine, its cores). Containers on one host share its kernel, so the
    kernel's boot id names the machine where the host name would name each container."""
    try:
        machine = Path("/proc/sys/kernel/random/boot_id").read_text().strip()
    except OSError:
        machine = socket.gethostname()
    return machine, os.cpu_count() or 1


def usable_processes(processes: int, cores: int, *, shares_web: bool) -> int:
    """Decision processes that get a core each: a process beyond the cores only shares one
    (and the web server, on its own machine, needs a core of its own under load)."""
    return max(1, min(processes, cores - 1 if shares_web else cores))


def combined(config: StudyConfig, measured: Sequence[WorkerMeasurement], *,
             web_machine: str | None = None, think_time_s: float | None = None,
             web_ms_per_move: float | None = None) -> CapacityReport:
    """The capacity of Celery workers, each measured on its own machine: the sum over the
    machines of what their usable processes serve, at the slowest costs measured there.
    The costs shown are the slowest machine's; a fixed ``max_concurrent`` still rules."""
    deadline = deadline_of(config)
    think = config.capacity.think_time_s if think_time_s is None else think_time_s
    machines: dict[str, list[WorkerMeasurement]] = {}
    for worker in sorted(measured, key=lambda w: w.name):
        machines.setdefault(worker.machine, []).append(worker)
    shares, reports = [], []
    for machine, workers in machines.items():
        processes = sum(w.processes for w in workers)
        cores = max(w.cores for w in workers)
        counted = usable_processes(processes, cores, shares_web=machine == web_machine)
        costs = max((w.costs for w in workers), key=lambda c: max(x.mean_ms for x in c))
        report = capacity(config, costs, workers=counted, think_time_s=think)
        reports.append(report)
        shares.append(MachineShare(tuple(w.name for w in workers), processes, counted, cores,
                                   report.participants))
    if not reports:  # no worker connected: every decision would fall back
        return CapacityReport(config.slug, 0, deadline, think, (), 0)
    slowest = max(reports, key=lambda r: r.slowest.mean_ms)
    report = CapacityReport(config.slug, sum(r.workers for r in reports), deadline, think,
                            slowest.costs, sum(r.participants for r in reports), tuple(shares))
    return _finish(config, report, web_ms_per_move)


def stated_capacity(config: StudyConfig, *, workers: int, turns: int = 40,
                    web_ms_per_move: float | None = None) -> CapacityReport:
    """Measure and state: what start-up, ``validate-config`` and ``capacity`` print. A
    ``max_concurrent`` set in the config replaces the measured figure (costs still shown)."""
    report = capacity(config, measure_costs(config, turns=turns), workers=workers)
    return _finish(config, report, web_ms_per_move)


def web_limit(config: StudyConfig, web_ms_per_move: float,
              think_time_s: float | None = None) -> int:
    """The participants one web process serves at once: each move costs it
    ``web_ms_per_move`` of CPU (the request, the database write, the page; ``bench/load.py``
    prints it), and it stays below the same utilisation as the decision workers."""
    think = config.capacity.think_time_s if think_time_s is None else think_time_s
    period = turn_period_s(config, think)
    return math.floor(MAX_UTILISATION * period / (web_ms_per_move / 1e3) + 1e-9)


def _finish(config: StudyConfig, report: CapacityReport,
            web_ms_per_move: float | None) -> CapacityReport:
    """The web server's bound, then a fixed ``max_concurrent``, which replaces both."""
    if web_ms_per_move is not None:
        limit = web_limit(config, web_ms_per_move, report.think_time_s)
        report = replace(report, participants=min(report.participants, limit), web_limit=limit)
    fixed = config.capacity.max_concurrent
    return report if fixed == "auto" else replace(report, participants=int(fixed))


def _participants(workers: int, mean_s: float, p95_s: float, deadline: float,
                  period_s: float) -> int:
    if p95_s > deadline + GRACE_S:
        return 0  # even an idle worker answers late: the budget does not fit the deadline
    per_participant = mean_s / period_s  # worker-seconds per second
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


GENERATED_SAMPLE = "capacity-sample"  # the generated map that capacity is measured on


def _conditions_with_maps(config: StudyConfig) -> list[tuple[ConditionConfig, GridMap]]:
    """Every condition a participant meets, each once, with a map it is played on (for
    generated maps, one drawn with a fixed seed: the same statistics as those played)."""
    seen: dict[str, tuple[ConditionConfig, GridMap]] = {}
    for warmup in ([config.demo] if config.demo else []) + list(config.practice):
        condition = config.resolve_condition(warmup.condition)
        seen.setdefault(condition.id, (condition, grid_for(warmup.map)))
    generated = config.maps.generate
    main = (generate_map(rng=random.Random(0), name=GENERATED_SAMPLE,
                         **generated.generator_options())
            if generated is not None else grid_for(config.maps.pool[0]))
    for condition in config.conditions:
        seen.setdefault(condition.id, (condition, main))
    return list(seen.values())
