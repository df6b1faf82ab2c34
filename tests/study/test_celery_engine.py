"""Robot decisions on Celery: real worker processes and a real Redis broker (a private
``redis-server`` on a free port, so the test may stop and restart it). A decision made by a
worker equals the one made here; a worker killed mid-decision and a broker that goes away
each cost one fallback answer within the deadline, never a lost or doubled one; after a
broker restart decisions flow again."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import asdict, replace
from pathlib import Path

import pytest

from backend.study.celery_engine import CeleryDecisions
from backend.study.config import load_studies
from backend.study.decisions import DecisionRequest, compute_decision
from backend.study.game import initial_world
from tests.live_server import ROOT, free_port

pytestmark = pytest.mark.slow


def start_redis(port: int, folder: Path) -> subprocess.Popen[bytes]:
    process = subprocess.Popen(
        ["redis-server", "--port", str(port), "--bind", "127.0.0.1", "--save", "",
         "--appendonly", "no", "--dir", str(folder)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        if subprocess.run(["redis-cli", "-p", str(port), "ping"], capture_output=True,
                          text=True, check=False).stdout.strip() == "PONG":
            return process
        time.sleep(0.1)
    process.kill()
    raise RuntimeError("redis-server did not start")


def start_worker(broker: str, log: Path) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        [sys.executable, "-m", "backend", "decision-worker", "--concurrency", "1",
         "--broker", broker], cwd=ROOT, stdout=log.open("ab"), stderr=subprocess.STDOUT,
        start_new_session=True)


def stop(process: subprocess.Popen[bytes]) -> None:
    """Kill the worker and the decision processes it forked (its whole session)."""
    if process.poll() is None:
        os.killpg(process.pid, signal.SIGKILL)
    process.wait(timeout=10)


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
                           world=tuple(initial_world("MAP4", rules)), human_action=1,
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
        stop(worker)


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
            stop(worker)  # the whole worker, its decision process included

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
        stop(worker)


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
        stop(worker)


def test_a_server_on_the_celery_engine_serves_a_whole_study(broker: tuple[str, int, Path],
                                                            tmp_path: Path) -> None:
    from sqlalchemy import create_engine, func, select
    from sqlalchemy.orm import Session

    from backend.bots import RunSettings, run_bots
    from backend.db.models import Step
    from backend.humans.population import parse_population
    from tests.live_server import copy_study_config, serve

    url, _, folder = broker
    worker = start_worker(url, folder / "worker.log")
    try:
        studies = copy_study_config(tmp_path / "studies")
        env = {"STUDY_DECISION_ENGINE": "celery", "STUDY_CELERY_BROKER_URL": url}
        with serve(tmp_path, studies, env=env) as server:
            (result,) = run_bots(RunSettings(url=server.url, study="demo", n=1, seed=4,
                                             populations=parse_population(
                                                 "static:psi=0.8,theta=0.8"), timeout_s=30))
            assert result.completed, (result.failure, server.log_text()[-2000:])
            engine = create_engine(f"sqlite:///{server.database}")
            with Session(engine) as session:
                steps = session.scalar(select(func.count()).select_from(Step))
                fallbacks = session.scalar(select(func.count()).select_from(Step)
                                           .where(Step.fallback.is_not(None)))
            engine.dispose()
            assert steps and steps > 10 and fallbacks == 0
    finally:
        stop(worker)
