"""Robot decisions for live rounds, computed from persisted state in a worker pool.

A ``DecisionRequest`` carries everything a decision needs (the condition's policy settings,
the map's name, the rules, the world state, the human's proposal, the policy's snapshot and a
seed), so any worker process, on any host, computes the same decision. ``DecisionPool`` runs
requests in worker processes with a hard deadline on top of the planner's own time bound: a
worker that crashes or overruns is abandoned and a safe fallback (no assistance) answers; the
step records why.

Workers come from a fork server, never a plain fork of the web server: a forked child would
inherit every open client connection, so a connection the server closes (keep-alive timeout)
would stay open in the child, and a browser reusing it would wait forever for an answer.
Every worker ends with the server, even after ``kill -9`` (``orphans.die_with``); the fork
server and the resource tracker then exit by themselves.
"""

from __future__ import annotations

import asyncio
import functools
import multiprocessing
import os
import random
import threading
import time
import zlib
from concurrent.futures import CancelledError, Future, ProcessPoolExecutor, ThreadPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeout
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field, replace
from typing import Any

from backend.domain.actions import HumanAction, RobotAction
from backend.domain.grid import GridMap
from backend.domain.mapfile import parse_map_text
from backend.domain.rules import Game, WorldState
from backend.domain.views import robot_view
from backend.map_library import study_maps
from backend.planning.map_tilt import STUDY_TILT
from backend.planning.pomcp import PlannerConfig
from backend.planning.worlds import STUDY_PRIOR
from backend.policies.base import NoAssistPolicy, RobotPolicy
from backend.policies.heuristic import HeuristicPolicy
from backend.policies.planner import (
    PlannerPolicy,
    PlannerPolicyConfig,
    adversarial_bayes_pomcp,
    bayes_pomcp,
    pomcp,
)
from backend.study.decisions.orphans import die_with
from backend.study.definitions.answer_time import MIN_SEARCH_S, search_deadline_s
from backend.study.definitions.stored import round_params

PLANNER_FACTORIES = {"bayes_pomcp": bayes_pomcp, "adv_bayes_pomcp": adversarial_bayes_pomcp,
                     "pomcp": pomcp}
# threads that wait for a worker on behalf of async routes (waiting costs no CPU): enough for
# every participant of a busy study to have a move in flight at once
WAITING_THREADS = 256
NO_EXPLANATION_ACTIONS = (int(RobotAction.NO_ASSIST), int(RobotAction.INTERRUPT),
                          int(RobotAction.TAKE_CONTROL))


def turn_seed(round_seed: int, turn: int) -> int:
    """The robot's random stream for one turn: a replay of the round reproduces it."""
    return zlib.crc32(f"{round_seed}:{turn}".encode())


@dataclass(frozen=True)
class DecisionRequest:
    settings: dict[str, Any]  # the condition: policy, style, planner block
    map_name: str
    rules: dict[str, Any]  # Round.rules: a rule it does not name reads as stored.LEGACY_RULES
    world: tuple[Any, ...]
    human_action: int
    policy_state: dict[str, Any]
    seed: int
    map_text: str | None = None  # the round's stored map; None: the library map of map_name
    # where the map came from (Round.map_source): "generated" maps are the study generator's,
    # and the planner's map prior is the generator's own (``planning.map_tilt.STUDY_TILT``)
    map_source: str | None = None


@dataclass(frozen=True)
class DecisionResult:
    action: int
    info: dict[str, Any]
    policy_state: dict[str, Any]
    seconds: float
    fallback: str | None = None
    n_sims: int | None = field(default=None)


@functools.lru_cache(maxsize=1)
def _maps() -> dict[str, GridMap]:
    return study_maps().maps


@functools.lru_cache(maxsize=256)
def _parsed(map_text: str, map_name: str) -> GridMap:
    return parse_map_text(map_text, source=map_name)


def grid_for(map_name: str, map_text: str | None = None) -> GridMap:
    """The map a round is played on: its stored text when it has one (generated maps exist
    nowhere else), else the library map of that name (rounds stored before maps were kept)."""
    if map_text is not None:
        return _parsed(map_text, map_name)
    return _maps()[map_name]


def time_bound(settings: dict[str, Any]) -> float | None:
    """A condition's search bound: ``max_time_s``, and with an answer time
    (``min_decision_time_s``) no later than the margin before it, so that a slow search never
    makes one robot answer later than the others (``definitions.answer_time``)."""
    planner = settings.get("planner") or {}
    bound = planner.get("max_time_s")
    hold = settings.get("min_decision_time_s")
    if hold:
        # a hold too short to search in is refused in a study file; a stored one still gets
        # the shortest search rather than none
        before = max(search_deadline_s(float(hold)), MIN_SEARCH_S)
        bound = before if bound is None else min(float(bound), before)
    return float(bound) if bound is not None else None


def world_model(planner: dict[str, Any]) -> str:
    """The planner block's world model; rounds stored before the setting was renamed say
    ``robot_knowledge`` (robot: the robot's beliefs as the truth, i.e. ``robot_map``)."""
    legacy = planner.get("robot_knowledge")
    if legacy is not None:
        return "robot_map" if legacy == "robot" else str(legacy)
    return str(planner.get("world_model", "belief"))


def build_policy(settings: dict[str, Any], grid: GridMap,
                 map_source: str | None = None) -> RobotPolicy:
    """The robot of one condition (a study config's condition block, as a dict) on a map from
    ``map_source`` (a generated map is planned with the generator's own prior)."""
    policy = settings["policy"]
    if policy == "no_assist":
        return NoAssistPolicy()
    if policy == "heuristic":
        return HeuristicPolicy(RobotAction[str(settings["style"]).upper()])
    if policy in PLANNER_FACTORIES:
        planner = settings.get("planner") or {}
        search = PlannerConfig(n_sims=int(planner.get("n_sims", 100)),
                               max_time_s=time_bound(settings))
        world = world_model(planner)
        config: PlannerPolicyConfig = PLANNER_FACTORIES[policy](search, world_model=world)
        if map_source == "generated":
            config = replace(config, map_prior=STUDY_PRIOR, map_tilt=STUDY_TILT)
        if not planner.get("explain", True):
            config = replace(config, robot_actions=NO_EXPLANATION_ACTIONS)
        return PlannerPolicy(config, true_map=grid if world == "true_map" else None)
    raise ValueError(f"unknown policy {policy!r}")


def compute_decision(request: DecisionRequest) -> DecisionResult:
    """One robot decision (runs in a worker process)."""
    start = time.perf_counter()
    grid = grid_for(request.map_name, request.map_text)
    game = Game(grid, round_params(request.rules))
    world = WorldState(*request.world)
    policy = build_policy(request.settings, grid, request.map_source)
    policy.restore(request.policy_state)
    view = robot_view(game, world, HumanAction(request.human_action))
    decision = policy.decide(view, random.Random(request.seed))
    info = dict(decision.info)
    n_sims = info.get("n_sims")
    return DecisionResult(action=int(decision.action), info=info,
                          policy_state=policy.snapshot(),
                          seconds=time.perf_counter() - start,
                          n_sims=int(n_sims) if isinstance(n_sims, int) else None)


FALLBACK_POLICIES = ("no_assist", "heuristic")


def fallback_decision(request: DecisionRequest, reason: str, seconds: float,
                      policy: str = "no_assist") -> DecisionResult:
    """The safe answer when a worker fails, computed here (it must not need a worker): no
    assistance, or the heuristic robot (cheap, no search); the policy's memory is unchanged
    either way, so the next decision continues from the last good one."""
    if policy == "heuristic":
        grid = grid_for(request.map_name, request.map_text)
        game = Game(grid, round_params(request.rules))
        view = robot_view(game, WorldState(*request.world), HumanAction(request.human_action))
        style = str(request.settings.get("style") or "interrupt_explain").upper()
        robot = HeuristicPolicy(RobotAction[style] if style in RobotAction.__members__
                                and RobotAction[style].intervenes
                                else RobotAction.INTERRUPT_EXPLAIN)
        decision = robot.decide(view, random.Random(request.seed))
        return DecisionResult(action=int(decision.action),
                              info={"searched": False, "fallback_policy": "heuristic",
                                    **decision.info},
                              policy_state=request.policy_state, seconds=seconds,
                              fallback=reason)
    if policy != "no_assist":
        raise ValueError(f"unknown fallback policy {policy!r}; expected one of "
                         f"{', '.join(FALLBACK_POLICIES)}")
    return DecisionResult(action=int(RobotAction.NO_ASSIST),
                          info={"searched": False, "fallback_policy": "no_assist"},
                          policy_state=request.policy_state, seconds=seconds, fallback=reason)


def configured_fallback() -> str:
    """``STUDY_DECISION_FALLBACK`` (read only when a pool is made without an explicit one)."""
    from backend.settings import Settings

    return Settings().decision_fallback


def waiting_threads() -> ThreadPoolExecutor:
    """Threads that wait for a decision on behalf of async routes (waiting costs no CPU)."""
    return ThreadPoolExecutor(WAITING_THREADS, thread_name_prefix="decision-wait")


def _worker_pid() -> int:
    return multiprocessing.current_process().pid or 0


class DecisionPool:
    """Worker processes for robot decisions (``workers=0``: compute in the calling thread,
    which the tests use; the request handlers already run outside the event loop).

    At most ``in_flight_per_worker`` decisions per worker are in the pool at once (two: while
    a worker searches, the next request already waits beside it, so the worker never sits idle
    while the web process hands results back and forth); a request waits for a place (up to
    ``queue_wait_s``) before its deadline starts, so a queue of busy participants never looks
    like a stuck worker. The deadline of a request queued beside a busy worker allows for the
    search ahead of it (an idle worker's is the time bound plus the grace). A request that
    finds no place for that long, or whose worker dies or overruns, gets the safe fallback; a
    restart never fails other requests.
    """

    def __init__(self, workers: int, *, grace_s: float = 2.0, queue_wait_s: float = 10.0,
                 fallback: str | None = None, in_flight_per_worker: int = 2) -> None:
        if in_flight_per_worker < 1:
            raise ValueError("in_flight_per_worker must be at least 1")
        self.workers = workers
        self.in_flight = in_flight_per_worker
        self.fallback = configured_fallback() if fallback is None else fallback
        if self.fallback not in FALLBACK_POLICIES:
            raise ValueError(f"unknown fallback policy {self.fallback!r}; expected one of "
                             f"{', '.join(FALLBACK_POLICIES)}")
        self.grace_s = grace_s
        self.queue_wait_s = queue_wait_s
        self._pool: ProcessPoolExecutor | None = None
        self._slots = threading.BoundedSemaphore(max(workers, 1) * in_flight_per_worker)
        # guards creating, submitting to and replacing the executor: a submit that raced a
        # restart could start a worker in the dying pool that nothing would ever stop
        self._lock = threading.RLock()
        self._waiters: ThreadPoolExecutor | None = None
        self._in_pool = 0  # decisions submitted and not yet answered
        self._queued = 0  # decisions waiting for a place in the pool
        self.fallbacks = 0  # answered by the safe fallback since start-up

    def stats(self) -> dict[str, int]:
        """The live queue, for the dashboard: decisions being computed or waiting beside a
        busy worker, decisions waiting for a place, and fallbacks since start-up."""
        return {"workers": self.workers, "in_pool": self._in_pool, "queued": self._queued,
                "fallbacks": self.fallbacks}

    def _executor(self) -> ProcessPoolExecutor:
        with self._lock:
            if self._pool is None:
                context = multiprocessing.get_context("forkserver")
                # workers fork from a server that already imported the planner: fast restarts
                context.set_forkserver_preload([__name__])
                # each worker ends with this process, however it ends
                self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=context,
                                                 initializer=die_with, initargs=(os.getpid(),))
            return self._pool

    def start(self) -> list[int]:
        """Start every worker now (at server start-up), so the first participant's first
        decision does not wait for one; returns the workers' process ids."""
        if self.workers == 0:
            return []
        executor = self._executor()
        futures = [executor.submit(_worker_pid) for _ in range(self.workers)]
        return sorted({future.result(timeout=60) for future in futures})

    def decide(self, request: DecisionRequest) -> DecisionResult:
        start = time.perf_counter()
        if self.workers == 0:
            return compute_decision(request)
        with self._lock:
            self._queued += 1
        try:
            placed = self._slots.acquire(timeout=self.queue_wait_s)
        finally:
            with self._lock:
                self._queued -= 1
        if not placed:
            self.fallbacks += 1
            return fallback_decision(request, f"every decision worker was busy for "
                                              f"{self.queue_wait_s:.1f} s",
                                     time.perf_counter() - start, self.fallback)
        try:
            return self._run(request, start)
        finally:
            self._slots.release()

    async def decide_async(self, request: DecisionRequest) -> DecisionResult:
        """``decide`` for the event loop: the wait happens on a thread of the pool's own, so
        participants waiting for the robot never use up the threads the web server needs for
        everything else (database work included)."""
        with self._lock:
            self._waiters = self._waiters or waiting_threads()
            waiters = self._waiters
        return await asyncio.get_running_loop().run_in_executor(waiters, self.decide, request)

    def _run(self, request: DecisionRequest, start: float) -> DecisionResult:
        bound = time_bound(request.settings)
        with self._lock:
            # a request queued beside a busy worker waits for that search first
            searches = 1 + min(self._in_pool // max(self.workers, 1), self.in_flight - 1)
            self._in_pool += 1
        deadline = (bound if bound is not None else 5.0) * searches + self.grace_s
        try:
            with self._lock:
                executor = self._executor()
                future: Future[DecisionResult] = executor.submit(compute_decision, request)
            return future.result(timeout=deadline)
        except FutureTimeout:
            self._restart(executor)  # the stuck worker would hold its slot forever
            reason = f"decision exceeded {deadline:.1f} s"
        except (BrokenProcessPool, CancelledError):
            # the worker died, or another request's restart took this one's worker with it
            self._restart(executor)
            reason = "decision worker died"
        finally:
            with self._lock:
                self._in_pool -= 1
        self.fallbacks += 1
        return fallback_decision(request, reason, time.perf_counter() - start, self.fallback)

    def _restart(self, broken: ProcessPoolExecutor) -> None:
        """Replace ``broken`` (once, however many requests noticed it)."""
        with self._lock:
            if self._pool is not broken:
                return
            self._pool = None
            for process in list(getattr(broken, "_processes", {}).values()):
                process.kill()
            broken.shutdown(wait=False, cancel_futures=True)

    def close(self) -> None:
        waiters, self._waiters = self._waiters, None
        if waiters is not None:
            waiters.shutdown(wait=True)
        pool, self._pool = self._pool, None
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
