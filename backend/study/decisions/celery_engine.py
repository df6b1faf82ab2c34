"""Robot decisions as Celery tasks through Redis (or RabbitMQ), on workers on any machine.

``STUDY_DECISION_ENGINE=celery`` sends each decision to the broker at
``STUDY_CELERY_BROKER_URL`` (default ``redis://127.0.0.1:6379/0``; the answers come back
through the same Redis, or ``STUDY_CELERY_RESULT_URL``), and ``python -m backend
decision-worker`` starts a worker on any machine that reaches the broker: a lab adds capacity
by starting workers, and the web tier keeps nothing but the database. A ``DecisionRequest``
carries everything a decision needs, so any worker computes the same answer.

Why Celery on Redis: the decisions are small, CPU-bound tasks of milliseconds with a hard
answer time, sent from a web tier that must stay stateless. A Celery worker is one process
per core with a prefetch of one task (so a slow decision never holds another behind it on the
same process), Redis is already a service on the machines this runs on, a round trip through
it costs about a millisecond, and neither needs a cluster of its own (Ray needs a head node and
its object store, and its strengths, shared memory and actors, are not needed by a task whose
input and output are a few kilobytes of JSON).

Deadlines: the web process waits at most the time bound plus the grace for an answer. Past
that (a worker killed mid-decision, the broker gone) the safe fallback answers, the task is
revoked, and a late result is never read, so each move gets exactly one answer.

Capacity: every worker also listens on a queue of its own (Celery's ``worker_direct``), so
``measure_on`` can time a study's decisions on that worker's processes, on its machine: the
stated capacity is the sum of what each worker serves (``backend/study/decisions/calibration.py``).

CeleryDecisions raises nothing to its callers from ``decide``: every failure becomes a
fallback decision whose ``fallback`` says why. ``measure_on`` raises ``CalibrationFailed``.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict
from typing import Any

from celery import Celery
from celery.exceptions import TimeoutError as CeleryTimeout
from celery.utils.nodenames import worker_direct

from backend.study.decisions.capacity import (
    CalibrationFailed,
    ConditionCost,
    WorkerMeasurement,
    measure_costs,
    this_machine,
)
from backend.study.decisions.engine import (
    FALLBACK_POLICIES,
    DecisionRequest,
    DecisionResult,
    compute_decision,
    fallback_decision,
    time_bound,
    waiting_threads,
)
from backend.study.definitions import StudyConfig

TASK = "backend.decide"
MEASURE_TASK = "backend.measure_costs"
QUEUE = "decisions"
DEFAULT_BROKER = "redis://127.0.0.1:6379/0"


def make_celery(broker_url: str = DEFAULT_BROKER, result_url: str | None = None) -> Celery:
    app = Celery("backend.decisions", broker=broker_url, backend=result_url or broker_url)
    app.conf.update(
        task_serializer="json", result_serializer="json", accept_content=["json"],
        task_default_queue=QUEUE, worker_prefetch_multiplier=1,
        # a decision is cheap to redo and a late one is useless: acknowledge on receipt, and
        # let the web process's deadline (not a redelivery) cover a worker that dies
        task_acks_late=False, task_time_limit=30, result_expires=300,
        broker_connection_retry_on_startup=True, broker_connection_timeout=2,
        redis_socket_timeout=2, redis_socket_connect_timeout=2,
        broker_transport_options={"socket_timeout": 2, "socket_connect_timeout": 2},
        result_backend_transport_options={"retry_policy": {"timeout": 2}},
        worker_hijack_root_logger=False,
        # a queue per worker as well as the shared one: capacity is measured worker by worker
        worker_direct=True)
    app.task(name=TASK)(_decide)
    app.task(name=MEASURE_TASK)(_measure)
    return app


def _decide(payload: dict[str, Any]) -> dict[str, Any]:
    """The task: one decision from a request sent as JSON."""
    request = DecisionRequest(**{**payload, "world": tuple(payload["world"])})
    return asdict(compute_decision(request))


def _measure(config: dict[str, Any], turns: int) -> dict[str, Any]:
    """The task: time a study's decisions here, and say which machine this is."""
    costs = measure_costs(StudyConfig.model_validate(config), turns=turns)
    machine, cores = this_machine()
    return {"costs": [asdict(cost) for cost in costs], "machine": machine, "cores": cores}


class CeleryDecisions:
    """The decision engine on Celery, with ``DecisionPool``'s interface (``decide``,
    ``decide_async``, ``start``, ``stats``, ``close``)."""

    def __init__(self, broker_url: str = DEFAULT_BROKER, *, result_url: str | None = None,
                 grace_s: float = 2.0, fallback: str = "no_assist") -> None:
        if fallback not in FALLBACK_POLICIES:
            raise ValueError(f"unknown fallback policy {fallback!r}; expected one of "
                             f"{', '.join(FALLBACK_POLICIES)}")
        self._urls = (broker_url, result_url)
        self.app = make_celery(broker_url, result_url)
        self.grace_s = grace_s
        self.fallback = fallback
        self.fallbacks = 0
        self._in_flight = 0
        self._lock = threading.Lock()
        self._waiters: ThreadPoolExecutor | None = None
        self._workers = 0

    @property
    def workers(self) -> int:
        return self._workers

    def start(self) -> list[str]:
        """The workers connected now (their names); their process count is ``workers``."""
        return self.connected()

    def connected(self) -> list[str]:
        return sorted(self.processes())

    def processes(self) -> dict[str, int]:
        """Each connected worker's name and its number of decision processes."""
        try:
            stats = self.app.control.inspect(timeout=1.0).stats() or {}
        except Exception:  # the broker is down: no worker is reachable
            stats = {}
        found = {name: int(s.get("pool", {}).get("max-concurrency", 1))
                 for name, s in stats.items()}
        self._workers = sum(found.values())
        return found

    def measure_on(self, worker: str, processes: int, config: StudyConfig, *, turns: int = 40,
                   timeout_s: float = 120.0) -> WorkerMeasurement:
        """Time ``config``'s decisions on one worker (one of its processes, as a decision)."""
        try:
            sent = self.app.send_task(MEASURE_TASK, args=[config.model_dump(mode="json"), turns],
                                      queue=worker_direct(worker), expires=timeout_s)
            data = sent.get(timeout=timeout_s, propagate=True)
        except Exception as error:
            raise CalibrationFailed(f"worker {worker} did not measure {config.slug!r}: "
                                    f"{type(error).__name__}: {error}") from error
        return WorkerMeasurement(worker, processes, str(data["machine"]), int(data["cores"]),
                                 tuple(ConditionCost(**cost) for cost in data["costs"]))

    def decide(self, request: DecisionRequest) -> DecisionResult:
        start = time.perf_counter()
        bound = time_bound(request.settings)
        deadline = (bound if bound is not None else 5.0) + self.grace_s
        with self._lock:
            self._in_flight += 1
        sent = None
        try:
            sent = self.app.send_task(TASK, args=[asdict(request)], queue=QUEUE,
                                      expires=deadline)
            left = deadline - (time.perf_counter() - start)
            data = sent.get(timeout=max(left, 0.01), propagate=True)
            return DecisionResult(**data)
        except CeleryTimeout:
            reason = f"no decision worker answered within {deadline:.1f} s"
        except Exception as error:  # the broker or backend is unreachable, or the task failed
            reason = f"decision engine failed: {type(error).__name__}"
            self._renew()
        finally:
            with self._lock:
                self._in_flight -= 1
        if sent is not None:
            with contextlib.suppress(Exception):
                sent.revoke()  # never run it late; its result would not be read anyway
        self.fallbacks += 1
        return fallback_decision(request, reason, time.perf_counter() - start, self.fallback)

    def _renew(self) -> None:
        """A fresh Celery client after a failure: after a long broker outage Celery's result
        listener gives up for good ("the Celery application must be restarted")."""
        with self._lock:
            old, self.app = self.app, make_celery(*self._urls)
        with contextlib.suppress(Exception):
            old.close()

    async def decide_async(self, request: DecisionRequest) -> DecisionResult:
        with self._lock:
            self._waiters = self._waiters or waiting_threads()
            waiters = self._waiters
        return await asyncio.get_running_loop().run_in_executor(waiters, self.decide, request)

    def stats(self) -> dict[str, int]:
        return {"workers": self._workers, "in_pool": self._in_flight, "queued": 0,
                "fallbacks": self.fallbacks}

    def close(self) -> None:
        waiters, self._waiters = self._waiters, None
        if waiters is not None:
            waiters.shutdown(wait=True)
        self.app.close()


def worker_main(broker_url: str, result_url: str | None, concurrency: int) -> None:
    """A decision worker: one process per ``concurrency``, each taking one task at a time."""
    app = make_celery(broker_url, result_url)
    app.worker_main(["worker", "--loglevel=WARNING", "-Q", QUEUE, "--pool", "prefork",
                     "--concurrency", str(concurrency), "--without-gossip", "--without-mingle",
                     "--hostname", f"decisions-{os.getpid()}@%h"])
