"""How many participants the decision workers serve on time
(``backend/study/decisions/capacity.py``)."""

from __future__ import annotations

import pytest

from backend.study.decisions import capacity as cap
from backend.study.decisions.capacity import ConditionCost, capacity, deadline_of, measure_costs
from backend.study.definitions import load_studies
from tests.study.definitions.test_config import parse, variant


def costs(mean_ms: float, p95_ms: float) -> list[ConditionCost]:
    return [ConditionCost("cheap", "heuristic", 40, 0.1, 0.2),
            ConditionCost("dear", "bayes_pomcp", 40, mean_ms, p95_ms)]


def test_the_costliest_condition_and_the_utilisation_bound_set_the_figure() -> None:
    study = load_studies()["evaluation"]
    assert deadline_of(study) == 1.0 and study.capacity.think_time_s == 2.0
    report = capacity(study, costs(10.0, 20.0), workers=1)
    # a participant asks for 10 ms of a worker every 2 s + 1 s: 0.7 * 3 / 0.01 = 210
    assert report.participants == 210
    assert report.slowest.condition == "dear"
    assert (report.participants + 1) * 0.010 / 3.0 > cap.MAX_UTILISATION


def test_more_workers_serve_more_and_a_search_as_long_as_the_deadline_serves_nobody() -> None:
    study = load_studies()["evaluation"]
    one = capacity(study, costs(10.0, 20.0), workers=1).participants
    two = capacity(study, costs(10.0, 20.0), workers=2).participants
    assert two >= 2 * one - 1
    # the shipped study before issue 15: every planner move searched for the whole second
    assert capacity(study, costs(1190.0, 1280.0), workers=2).participants == 0
    # a long search that still fits: the wait in the queue is what limits it
    slow = capacity(study, costs(600.0, 700.0), workers=1)
    assert 0 < slow.participants < 0.7 * 3 / 0.6 + 1


def test_measured_costs_cover_every_condition_and_the_planner_costs_most() -> None:
    study = load_studies()["demo"]
    measured = {c.condition: c for c in measure_costs(study, turns=12)}
    assert set(measured) == {"demo_robot", "practice_robot", "interrupt_explain", "bayes_pomcp"}
    assert all(c.decisions == 12 and 0 < c.mean_ms <= c.p95_ms for c in measured.values())
    assert measured["bayes_pomcp"].mean_ms > measured["interrupt_explain"].mean_ms


def test_a_fixed_capacity_replaces_the_measured_one() -> None:
    fixed = parse(variant(lambda d: d.update(capacity={"max_concurrent": 3})))
    report = cap.stated_capacity(fixed, workers=1, turns=5)
    assert report.participants == 3 and report.costs


def worker(name: str, processes: int, machine: str, cores: int,
           measured: list[ConditionCost]) -> cap.WorkerMeasurement:
    return cap.WorkerMeasurement(name, processes, machine, cores, tuple(measured))


def test_workers_on_other_machines_add_up_and_a_slower_one_adds_less() -> None:
    study = load_studies()["evaluation"]
    fast, slow = costs(10.0, 20.0), costs(20.0, 40.0)
    report = cap.combined(study, [worker("a@lab1", 2, "m1", 8, fast),
                                  worker("b@lab2", 1, "m2", 4, slow)], web_machine="web")
    fast_share = capacity(study, fast, workers=2).participants
    slow_share = capacity(study, slow, workers=1).participants
    assert slow_share < capacity(study, fast, workers=1).participants
    assert report.participants == fast_share + slow_share
    assert report.workers == 3
    assert [(m.workers, m.counted, m.participants) for m in report.parts] == [
        (("a@lab1",), 2, fast_share), (("b@lab2",), 1, slow_share)]
    assert report.slowest.mean_ms == 20.0  # the costs shown are the slowest machine's
    assert "machine workers=b@lab2 processes=1 cores=4 counted=1" in "\n".join(report.lines())


def test_processes_count_only_up_to_the_cores_less_the_web_server_s() -> None:
    study = load_studies()["evaluation"]
    fast = costs(10.0, 20.0)
    one = capacity(study, fast, workers=1).participants
    # two workers beside the web server on one 2-core machine are no faster than one
    shared = cap.combined(study, [worker("a@vm", 1, "vm", 2, fast),
                                  worker("b@vm", 2, "vm", 2, fast)], web_machine="vm")
    (machine,) = shared.parts
    assert (machine.processes, machine.counted, shared.participants) == (3, 1, one)
    # the same workers on a machine of their own get both cores
    alone = cap.combined(study, [worker("a@vm", 1, "vm", 2, fast),
                                 worker("b@vm", 2, "vm", 2, fast)], web_machine="web")
    assert alone.parts[0].counted == 2
    assert alone.participants == capacity(study, fast, workers=2).participants
    assert cap.usable_processes(4, 1, shares_web=True) == 1  # a 1-core machine still answers
    assert cap.usable_processes(3, 8, shares_web=True) == 3


def test_with_cheap_robots_the_web_process_is_what_limits_a_study() -> None:
    study = load_studies()["evaluation"]
    # a move costs the web process 10 ms: 0.7 * 3 s / 10 ms = 210 participants
    assert cap.web_limit(study, 10.0) == 210
    cheap = [ConditionCost("h", "heuristic", 40, 0.05, 0.1)]
    free = capacity(study, cheap, workers=1)
    assert free.participants > 10_000 and free.web_limit is None
    bounded = cap._finish(study, free, 10.0)
    assert (bounded.participants, bounded.web_limit) == (210, 210)
    assert "web_limit=210" in bounded.lines()[0]
    # a dear robot stays below the web bound: the decisions' figure stands
    dear = cap._finish(study, capacity(study, costs(20.0, 40.0), workers=1), 10.0)
    assert dear.participants == capacity(study, costs(20.0, 40.0), workers=1).participants < 210
    many = cap.combined(study, [worker(f"w{i}@m{i}", 8, f"m{i}", 8, cheap) for i in range(3)],
                        web_ms_per_move=10.0)
    assert many.participants == 210


def test_no_connected_worker_serves_nobody_and_a_fixed_capacity_still_rules() -> None:
    study = load_studies()["evaluation"]
    none = cap.combined(study, [])
    assert (none.participants, none.workers, none.parts) == (0, 0, ())
    fixed = parse(variant(lambda d: d.update(capacity={"max_concurrent": 3})))
    assert cap.combined(fixed, [worker("a@x", 4, "m", 4, costs(10.0, 20.0))]).participants == 3


@pytest.mark.parametrize(("block", "where"), [
    ({"when_full": "queue"}, "capacity.when_full"),
    ({"max_concurrent": 0}, "capacity.max_concurrent"),
    ({"think_time_s": 0}, "capacity.think_time_s"),
    ({"thinktime": 2}, "capacity.thinktime"),
])
def test_a_bad_capacity_block_is_refused_with_its_field(block: dict[str, object],
                                                         where: str) -> None:
    from tests.study.definitions.test_config import the_problem
    assert where in the_problem(variant(lambda d: d.update(capacity=block)), where)
