"""Robot decisions from persisted state: snapshots, determinism, worker processes, fallback."""

from __future__ import annotations

import os
import random
import socket
import threading
from pathlib import Path
from typing import Any

import pytest

from backend.domain import Game, HumanAction, HumanResponse, RobotAction, RoundParams
from backend.domain.views import robot_view
from backend.map_library import load_maps
from backend.policies.heuristic import HeuristicPolicy
from backend.policies.planner import PlannerPolicy, bayes_pomcp
from backend.study.decisions.engine import (
    DecisionPool,
    DecisionRequest,
    DecisionResult,
    compute_decision,
)

BAYES = {"id": "b", "label": "B", "policy": "bayes_pomcp", "style": None,
         "planner": {"n_sims": 60, "max_time_s": None, "world_model": "belief",
                     "explain": True}}
HEURISTIC = {"id": "h", "label": "H", "policy": "heuristic", "style": "interrupt_explain"}


def _request(settings: dict[str, object], seed: int = 7,
             policy_state: dict[str, object] | None = None) -> DecisionRequest:
    grid = load_maps()["MAP4"]
    rules = {"max_steps": 80, "alpha": 10, "rho": 2, "kappa": 30, "detection_steps": 2,
             "interruption_steps": 1, "sensor_limit": None}
    world = Game(grid, RoundParams(**rules)).initial_state()  # type: ignore[arg-type]
    move = next(a for a in (HumanAction.MOVE_RIGHT, HumanAction.MOVE_DOWN)
                if grid.layout.step_table[world.pos][a.direction] >= 0)
    return DecisionRequest(settings=dict(settings), map_name="MAP4", rules=rules,
                           world=tuple(world), human_action=int(move),
                           policy_state=policy_state or {}, seed=seed)


def test_a_decision_is_a_function_of_its_request() -> None:
    first = compute_decision(_request(BAYES))
    again = compute_decision(_request(BAYES))
    assert (first.action, first.policy_state) == (again.action, again.policy_state)
    assert first.n_sims == 60 and first.fallback is None
    assert first.policy_state["particles"] == [[1, 1, 1, 1, 1, 1, 1, 1, 1000]]


def test_planner_snapshots_round_trip_the_belief() -> None:
    policy = PlannerPolicy(bayes_pomcp())
    rng = random.Random(0)
    for action, response in [(1, HumanResponse.COMPLIED), (2, HumanResponse.OPPOSED),
                             (1, HumanResponse.COMPLIED)]:
        policy.belief = policy.belief.update(action, response, rng)
    restored = PlannerPolicy(bayes_pomcp())
    restored.restore(policy.snapshot())
    assert restored.belief.particles == policy.belief.particles
    assert restored.belief.mean_compliance(1) == pytest.approx(3 / 4)
    for bad in ({"categories": 3, "particles": [[1] * 9]}, {"categories": 2, "particles": []},
                {"categories": 2, "particles": [[1, 1, 1, 1, 1, 1, 1, 0, 5]]}):
        with pytest.raises(ValueError):
            PlannerPolicy(bayes_pomcp()).restore(bad)


def test_heuristic_snapshots_keep_its_intervention_count() -> None:
    policy = HeuristicPolicy(RobotAction.INTERRUPT)
    policy.restore({"path_interventions": 3})
    assert policy.snapshot() == {"path_interventions": 3}
    with pytest.raises(ValueError):
        policy.restore({"path_interventions": -1})
    grid = load_maps()["MAP4"]
    game = Game(grid, RoundParams())
    view = robot_view(game, game.initial_state(), HumanAction.MOVE_RIGHT)
    assert policy.decide(view, random.Random(0)).info.get("trigger") != "longer_path"


def test_worker_processes_decide_exactly_as_the_caller_would() -> None:
    pool = DecisionPool(1, grace_s=30.0)
    try:
        for settings in (BAYES, HEURISTIC):
            inline = compute_decision(_request(settings))
            remote = pool.decide(_request(settings))
            assert remote.fallback is None
            assert (remote.action, remote.policy_state) == (inline.action, inline.policy_state)
    finally:
        pool.close()


def test_an_overrunning_worker_falls_back_to_no_assistance_and_the_pool_recovers() -> None:
    pool = DecisionPool(1, grace_s=0.001)
    slow = {**BAYES, "planner": {**BAYES["planner"], "n_sims": 10_000_000,  # type: ignore[dict-item]
                                 "max_time_s": 0.001}}
    try:
        result = pool.decide(_request(slow))
        assert result.action == int(RobotAction.NO_ASSIST)
        assert result.fallback is not None and "exceeded" in result.fallback
        assert result.policy_state == {}
        pool.grace_s = 30.0
        after = pool.decide(_request(HEURISTIC))
        assert after.fallback is None
    finally:
        pool.close()


def _socket_inodes(pid: int) -> set[str]:
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue  # closed while listing
        if target.startswith("socket:"):
            inodes.add(target)
    return inodes


def test_workers_never_hold_the_servers_client_connections() -> None:
    # A worker forked from the web server would keep every open client connection alive: the
    # server's keep-alive close would then never reach the browser, which later sends a
    # request on that connection and waits forever. Workers must start without them, also
    # when the pool restarts mid-study (after an overrun).
    with socket.create_server(("127.0.0.1", 0)) as listener:
        client = socket.create_connection(listener.getsockname())
        accepted, _ = listener.accept()
        ours = _socket_inodes(os.getpid())
        assert ours, "the test's own sockets must be visible"
        pool = DecisionPool(1, grace_s=0.001)
        try:
            for worker in pool.start():
                assert _socket_inodes(worker).isdisjoint(ours)
            slow = {**BAYES, "planner": {**BAYES["planner"],  # type: ignore[dict-item]
                                         "n_sims": 10_000_000, "max_time_s": 0.001}}
            assert pool.decide(_request(slow)).fallback is not None  # forces a restart
            for worker in pool.start():
                assert _socket_inodes(worker).isdisjoint(ours)
        finally:
            pool.close()
            client.close()
            accepted.close()


def _timed(seconds: float) -> dict[str, object]:
    return {**BAYES, "planner": {**BAYES["planner"],  # type: ignore[dict-item]
                                 "n_sims": 10_000_000, "max_time_s": seconds}}


def _decide_together(pool: DecisionPool, n: int, settings: dict[str, object]) -> list[Any]:
    results: list[Any] = [None] * n
    barrier = threading.Barrier(n)

    def one(i: int) -> None:
        barrier.wait()
        try:
            results[i] = pool.decide(_request(settings))
        except BaseException as error:  # the test fails on any exception, with its type
            results[i] = error

    threads = [threading.Thread(target=one, args=(i,)) for i in range(n)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    return results


def test_a_queue_of_requests_waits_its_turn_and_is_not_mistaken_for_a_stuck_worker() -> None:
    # six 0.3 s searches on one worker take 1.8 s in all, twice one search's deadline
    # (0.3 s + 0.6 s grace); each deadline must start when a worker takes the request
    pool = DecisionPool(1, grace_s=0.6, queue_wait_s=30.0)
    try:
        pool.start()
        results = _decide_together(pool, 6, _timed(0.3))
    finally:
        pool.close()
    assert all(isinstance(r, DecisionResult) for r in results), results
    assert [r.fallback for r in results] == [None] * 6


def test_requests_that_find_every_worker_busy_get_the_fallback_not_an_error() -> None:
    pool = DecisionPool(1, grace_s=5.0, queue_wait_s=0.2)
    try:
        pool.start()
        results = _decide_together(pool, 4, _timed(1.0))
    finally:
        pool.close()
    assert all(isinstance(r, DecisionResult) for r in results), results
    fallbacks = [r.fallback for r in results]
    assert fallbacks.count(None) == 2  # the search and the one queued beside it
    assert all("busy" in f for f in fallbacks if f is not None)
    assert all(r.action == int(RobotAction.NO_ASSIST) for r in results if r.fallback)


def test_an_overrun_restart_does_not_fail_requests_on_other_workers() -> None:
    pool = DecisionPool(2, grace_s=0.001, queue_wait_s=30.0)
    try:
        pool.start()
        results = _decide_together(pool, 4, _timed(0.001))  # no answer can come in 2 ms
    finally:
        pool.close()
    assert all(isinstance(r, DecisionResult) for r in results), results
    assert all(r.fallback is not None for r in results)
