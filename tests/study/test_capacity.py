"""How many participants the decision workers serve on time (``backend/study/capacity.py``)."""

from __future__ import annotations

import pytest

from backend.study import capacity as cap
from backend.study.capacity import ConditionCost, capacity, deadline_of, measure_costs
from backend.study.config import load_studies
from tests.study.test_config import parse, variant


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


@pytest.mark.parametrize(("block", "where"), [
    ({"when_full": "queue"}, "capacity.when_full"),
    ({"max_concurrent": 0}, "capacity.max_concurrent"),
    ({"think_time_s": 0}, "capacity.think_time_s"),
    ({"thinktime": 2}, "capacity.thinktime"),
])
def test_a_bad_capacity_block_is_refused_with_its_field(block: dict[str, object],
                                                         where: str) -> None:
    from tests.study.test_config import the_problem
    assert where in the_problem(variant(lambda d: d.update(capacity=block)), where)
