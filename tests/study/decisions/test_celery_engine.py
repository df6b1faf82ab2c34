"""Robot decisions on Celery: real worker processes and a real Redis broker (a private
``redis-server`` on a free port, so the test may stop and restart it). A decision made by a
worker equals the one made here; a worker killed mid-decision and a broker that goes away
each cost one fallback answer within the deadline, never a lost or doubled one; after a
broker restart decisions flow again. Each worker measures its own decisions, and the stated
capacity follows the workers as they join and leave."""

from __future__ import annotations

import subprocess
import threading
import time
from collections.abc import Iterator
from dataclasses import asdict, replace
from pathlib import Path

import pytest

from backend.study.decisions.celery_engine import CeleryDecisions
from backend.study.decisions.engine import DecisionRequest, compute_decision, grid_for
from backend.study.definitions import load_studies
from backend.study.participation.game import initial_world
from tests.brokers import start_redis, start_worker, stop_worker
from tests.live_server import free_port

pytestmark = pytest.mark.slow


def wait_for_worker(engine: CeleryDecisions, timeout_s: float = 60) -> None:
    deadline = time.monotonic() + timeout_s
    while not engine.connected():
        if time.monotonic() > deadline:
            raise RuntimeError("no decision worker connected")
        time.sleep(0.5)


def request(*, slow: bool = False, seed: int = 1) -> DecisionRequest:
    study = load_studies()["evaluation"]
    settings = study.condition("bayes_pomcp").model_dump(mode="json")
    if slow:  # a search that runs until its 2 s bound
        settings = {**settings, "planner": {**settings["planner"], "n_sims": 10_000_000,
                                            "max_time_s": 2.0}}
    rules = asdict(study.round_params())
    return DecisionRequest(settings=settings, map_name="MAP4", rules=rules,
                           world=tuple(initial_world(grid_for("MAP4"), rules)), human_action=1,
                           policy_state={}, seed=seed)


@pytest.fixture
def broker(tmp_path: Path) -> Iterator[tuple[str, int, Path]]:
    port = free_port()
    redis = start_redis(port, tmp_path)
    try:
        yield f"redis://127.0.0.1:{port}/0", port, tmp_path
    finally:
        redis.kill()
        redis.wait(timeout=10)


def test_a_worker_decides_as_this_process_would(broker: tuple[str, int, Path]) -> None:
    url, _, folder = broker
    worker = start_worker(url, folder / "worker.log")
    engine = CeleryDecisions(url, grace_s=2.0)
    try:
        wait_for_worker(engine)
        assert engine.workers == 1 and engine.stats()["workers"] == 1
        for seed in (1, 2, 3):
            remote, local = engine.decide(request(seed=seed)), compute_decision(request(seed=seed))
            assert remote.fallback is None
            assert (remote.action, remote.policy_state) == (local.action, local.policy_state)
        assert engine.fallbacks == 0
    finally:
        engine.close()
        stop_worker(worker)


def test_a_worker_killed_mid_decision_costs_one_fallback_within_the_deadline(
        broker: tuple[str, int, Path]) -> None:
    url, _, folder = broker
    log = folder / "worker.log"
    worker = start_worker(url, log)
    engine = CeleryDecisions(url, grace_s=1.0)
    try:
        wait_for_worker(engine)
        engine.decide(request())  # warm: the worker has imported the planner
        killer_at = time.monotonic() + 0.7
        started = time.monotonic()
        def kill_soon() -> None:
            time.sleep(max(0.0, killer_at - time.monotonic()))
            stop_worker(worker)  # the whole worker, its decision process included

        threading.Thread(target=kill_soon).start()
        answer = engine.decide(request(slow=True))
        took = time.monotonic() - started
        assert answer.fallback is not None and "no decision worker answered" in answer.fallback
        assert answer.action == 0  # the safe answer: no assistance
        assert took <= 2.0 + 1.0 + 0.5  # the time bound plus the grace (and a little)
        assert engine.fallbacks == 1
        # a new worker takes over; the lost task is not answered a second time
        worker = start_worker(url, log)
        wait_for_worker(engine)
        again = engine.decide(request(seed=5))
        assert again.fallback is None and engine.fallbacks == 1
    finally:
        engine.close()
        stop_worker(worker)


def test_decisions_flow_again_after_the_broker_restarts(broker: tuple[str, int, Path],
                                                        tmp_path: Path) -> None:
    url, port, folder = broker
    worker = start_worker(url, folder / "worker.log")
    engine = CeleryDecisions(url, grace_s=1.0)
    try:
        wait_for_worker(engine)
        assert engine.decide(request()).fallback is None
        subprocess.run(["redis-cli", "-p", str(port), "shutdown", "nosave"], check=False,
                       capture_output=True)
        time.sleep(0.5)
        started = time.monotonic()
        down = engine.decide(replace(request(), seed=9))
        assert down.fallback is not None  # no broker: the safe answer, on time
        assert time.monotonic() - started <= 0.5 + 1.0 + 2.0
        restarted = start_redis(port, tmp_path)
        try:
            deadline = time.monotonic() + 60
            while True:  # the worker and this client reconnect by themselves
                answer = engine.decide(replace(request(), seed=10))
                if answer.fallback is None or time.monotonic() > deadline:
                    break
                time.sleep(1)
            assert answer.fallback is None
        finally:
            restarted.kill()
            restarted.wait(timeout=10)
    finally:
        engine.close()
        stop_worker(worker)


def processes_become(engine: CeleryDecisions, count: int, timeout_s: float = 60) -> None:
    deadline = time.monotonic() + timeout_s
    while len(engine.processes()) != count:
        if time.monotonic() > deadline:
            raise RuntimeError(f"expected {count} workers, have {engine.processes()}")
        time.sleep(0.5)


def test_each_worker_measures_itself_and_the_capacity_follows_the_workers(
        broker: tuple[str, int, Path]) -> None:
    from backend.study.decisions.calibration import WorkerCalibration
    from backend.study.decisions.capacity import CapacityReport, capacity, this_machine

    url, _, folder = broker
    study = load_studies()["evaluation"]
    first = start_worker(url, folder / "a.log", concurrency=1)
    second = None
    engine = CeleryDecisions(url)
    reports: dict[str, CapacityReport] = {}
    watch = WorkerCalibration(engine, {"evaluation": study}, reports, turns=8)
    # the workers run here: as if the web server were elsewhere, then as it is, beside them
    watch.web_machine = "another machine"
    try:
        wait_for_worker(engine)
        assert watch.refresh()
        one = reports["evaluation"]
        (machine,) = one.parts
        (name_a,) = machine.workers
        assert (machine.processes, machine.counted) == (1, 1)
        measured = watch.measured[name_a]["evaluation"]
        assert measured.machine == this_machine()[0] and measured.cores == this_machine()[1]
        assert {c.condition for c in measured.costs} >= {"heuristic", "bayes_pomcp",
                                                        "adv_bayes_pomcp"}
        assert all(c.decisions == 8 for c in measured.costs)
        # the figure is what that worker's own measurement gives
        assert one.participants == capacity(study, measured.costs, workers=1).participants > 0
        assert not watch.refresh()  # nothing changed: nobody is measured again

        second = start_worker(url, folder / "b.log", concurrency=2)
        processes_become(engine, 2)
        assert watch.refresh()
        (both,) = reports["evaluation"].parts  # one machine, two workers
        assert len(both.workers) == 2 and both.processes == 3
        assert both.counted == min(3, this_machine()[1])
        assert reports["evaluation"].participants > one.participants or both.counted == 1
        watch.web_machine = this_machine()[0]  # the web server here too: it keeps a core
        watch.measured.clear()
        watch.refresh()
        assert reports["evaluation"].parts[0].counted == max(1, min(3, this_machine()[1] - 1))

        stop_worker(first)
        processes_become(engine, 1)
        assert watch.refresh()
        (left,) = reports["evaluation"].parts
        assert left.processes == 2 and name_a not in watch.measured

        stop_worker(second)
        processes_become(engine, 0)
        watch.refresh()
        assert reports["evaluation"].participants == 0  # nobody could answer: entry waits
    finally:
        engine.close()
        stop_worker(first)
        if second is not None:
            stop_worker(second)


def test_a_server_on_celery_holds_newcomers_until_a_worker_joins_then_serves_a_whole_study(
        broker: tuple[str, int, Path], tmp_path: Path) -> None:
    import httpx
    from sqlalchemy import create_engine, func, select
    from sqlalchemy.orm import Session

    from backend.bots import RunSettings, run_bots
    from backend.db.models import Step
    from backend.humans.population import parse_population
    from tests.live_server import copy_study_config, serve

    url, _, folder = broker
    worker = None
    try:
        studies = copy_study_config(tmp_path / "studies")
        env = {"STUDY_DECISION_ENGINE": "celery", "STUDY_CELERY_BROKER_URL": url,
               "STUDY_CAPACITY_CALIBRATION": "startup", "STUDY_CAPACITY_REFRESH_S": "1"}
        with serve(tmp_path, studies, env=env) as server:
            def stated() -> int | None:
                value = httpx.get(f"{server.url}/health", timeout=5).json()["capacity"]["demo"]
                return value if isinstance(value, int) else None

            deadline = time.monotonic() + 30
            while stated() is None and time.monotonic() < deadline:
                time.sleep(0.2)
            assert stated() == 0  # no worker yet: nobody would get an answer
            entry = httpx.post(f"{server.url}/api/v1/studies/demo/participants",
                               json={"recruitment": {}}, timeout=5)
            assert entry.status_code == 503 and entry.json()["error"] == "study_busy"

            worker = start_worker(url, folder / "worker.log")
            deadline = time.monotonic() + 90
            while not stated() and time.monotonic() < deadline:
                time.sleep(0.5)
            assert (stated() or 0) > 0, server.log_text()[-2000:]
            # the server tells the experimenter, first with nobody, then with the worker
            assert "capacity: study=demo workers=0 " in server.log_text()
            assert "capacity: study=demo workers=1 " in server.log_text()
            (result,) = run_bots(RunSettings(url=server.url, study="demo", n=1, seed=4,
                                             populations=parse_population(
                                                 "static:psi=0.8,theta=0.8"), timeout_s=30,
                                             entry_key=server.entry_key("demo")))
            assert result.completed, (result.failure, server.log_text()[-2000:])
            engine = create_engine(f"sqlite:///{server.database}")
            with Session(engine) as session:
                steps = session.scalar(select(func.count()).select_from(Step))
                fallbacks = session.scalar(select(func.count()).select_from(Step)
                                           .where(Step.fallback.is_not(None)))
            engine.dispose()
            assert steps and steps > 10 and fallbacks == 0
    finally:
        if worker is not None:
            stop_worker(worker)
