"""Equal decision time in the study file and at run time: one answer time for the main
rounds, planner searches that end a safety margin before it (refused when written too close,
bounded when left unset), and stored versions that keep loading."""

from __future__ import annotations

import copy
from collections.abc import Callable
from typing import Any

import pytest
import yaml

from backend.domain.rules import Game
from backend.map_library import load_maps
from backend.study.decisions.engine import DecisionRequest, compute_decision, time_bound
from backend.study.definitions import (
    INSTRUMENTS_DIR,
    STUDY_CONFIG_DIR,
    ConditionConfig,
    StudyConfig,
    parse_study,
)
from backend.study.definitions.answer_time import search_deadline_s, search_margin_s
from backend.study.definitions.instruments import load_instruments
from backend.study.definitions.stored import config_from_snapshot, round_params
from backend.study.errors import ConfigError

MAPS = load_maps()
INSTRUMENTS = load_instruments(INSTRUMENTS_DIR)
# the demo study: conditions.0 a heuristic, conditions.1 Bayes-POMCP (max_time_s: 0.5)
DEMO: dict[str, Any] = yaml.safe_load((STUDY_CONFIG_DIR / "demo.yaml").read_text())


def held(seconds: float | None, *, planner: dict[str, Any] | None = None,
         change: Callable[[dict[str, Any]], object] | None = None) -> str:
    """The demo with both conditions answering after ``seconds``; ``planner`` replaces the
    planner block (``{}``: every setting left at its default)."""
    data = copy.deepcopy(DEMO)
    for condition in data["conditions"]:
        condition["min_decision_time_s"] = seconds
    if planner is not None:
        data["conditions"][1]["planner"] = planner
    if change is not None:
        change(data)
    return yaml.safe_dump(data, sort_keys=False)


def parse(text: str) -> StudyConfig:
    return parse_study(text, "demo.yaml", maps=MAPS, instruments=INSTRUMENTS)


def problems(text: str) -> list[str]:
    with pytest.raises(ConfigError) as info:
        parse(text)
    lines = info.value.message.splitlines()
    assert all(". Fix: " in line for line in lines), lines
    return lines


# --- one answer time for the main rounds ------------------------------------------------------
def test_a_hold_on_one_condition_only_is_refused_naming_both() -> None:
    (line,) = problems(held(None, change=lambda d: d["conditions"][0].update(
        min_decision_time_s=1.0)))
    assert line.startswith("demo.yaml: conditions.1.min_decision_time_s: bayes_pomcp answers "
                           "after no hold but interrupt_explain after 1 s")
    assert "tell the robots apart" in line
    assert line.endswith("Fix: give every condition min_decision_time_s: 1")
    # one hold for all, or none at all, loads; the demo's inline robot (no condition a
    # participant compares) need not share it
    study = parse(held(1.0))
    assert {c.min_decision_time_s for c in study.conditions} == {1.0}
    assert study.demo is not None and isinstance(study.demo.condition, ConditionConfig)
    assert study.demo.condition.min_decision_time_s is None
    assert parse(held(None)).conditions[0].min_decision_time_s is None


def test_different_holds_are_refused_for_each_condition_off_the_longest() -> None:
    text = held(1.0, change=lambda d: d["conditions"][1].update(min_decision_time_s=0.8))
    (line,) = problems(text)
    assert "conditions.1.min_decision_time_s: bayes_pomcp answers after 0.8 s" in line


# --- searches end a margin before the answer time ---------------------------------------------
def test_the_margin_is_the_larger_of_0_2_s_and_a_fifth_of_the_hold() -> None:
    assert search_margin_s(0.3) == 0.2 and search_deadline_s(0.3) == pytest.approx(0.1)
    assert search_margin_s(2.0) == pytest.approx(0.4)
    assert search_deadline_s(2.0) == pytest.approx(1.6)


@pytest.mark.parametrize(("hold", "max_time_s", "limit"), [(1.0, 1.0, 0.8), (1.0, 0.81, 0.8),
                                                           (2.0, 1.7, 1.6)])
def test_an_explicit_search_bound_too_close_to_the_hold_is_refused(
        hold: float, max_time_s: float, limit: float) -> None:
    (line,) = problems(held(hold, planner={"n_sims": 100, "max_time_s": max_time_s}))
    assert line.startswith(f"demo.yaml: conditions.1.planner.max_time_s: a {max_time_s:g} s "
                           f"search ends too close to the {hold:g} s answer time")
    assert f"Fix: set max_time_s to at most {limit:g}, or remove it" in line
    # at the limit, or below it, it loads
    for fine in (limit, limit / 2):
        planner = parse(held(hold, planner={"n_sims": 100, "max_time_s": fine})
                        ).conditions[1].planner
        assert planner is not None and planner.max_time_s == fine


@pytest.mark.parametrize("planner", [{}, {"n_sims": 1_000_000, "max_time_s": None}])
def test_an_unset_search_bound_loads_and_is_bounded_at_run_time(planner: dict[str, Any]
                                                                ) -> None:
    # the default max_time_s (0.5 s) or none at all, with a 0.3 s hold
    study = parse(held(0.3, planner=planner))
    settings = study.conditions[1].model_dump(mode="json")
    bound = time_bound(settings)
    assert bound is not None and bound == pytest.approx(0.1)


def test_a_hold_too_short_to_search_in_is_refused_for_a_planner() -> None:
    (line,) = problems(held(0.2, planner={"n_sims": 100, "max_time_s": None}))
    assert line.startswith("demo.yaml: conditions.1.min_decision_time_s: 0.2 s leaves "
                           "bayes_pomcp no time to search")
    assert "Fix: set min_decision_time_s to at least 0.25" in line
    # a robot that does not search can answer that fast
    heuristic = {"id": "take_control", "label": "Robot B", "policy": "heuristic",
                 "style": "take_control", "min_decision_time_s": 0.2}
    assert parse(held(0.2, change=lambda d: d["conditions"].__setitem__(1, heuristic)))


def test_an_inline_planner_robot_is_checked_too() -> None:
    demo_robot = {"id": "demo_robot", "label": "Demo robot", "policy": "bayes_pomcp",
                  "min_decision_time_s": 1.0, "planner": {"max_time_s": 1.0}}
    (line,) = problems(held(1.0, change=lambda d: d["demo"].update(condition=demo_robot)))
    assert line.startswith("demo.yaml: demo.condition.planner.max_time_s: a 1 s search")


def test_a_stored_version_with_the_old_bound_still_loads_and_is_bounded() -> None:
    # what the finding ran (max_time_s equal to the hold), stored before this rule existed:
    # participants of that version keep playing, and their robots answer in time
    snapshot = parse(held(1.0)).model_dump(mode="json")
    snapshot["conditions"][1]["planner"]["max_time_s"] = 1.0
    stored = config_from_snapshot(snapshot)
    bound = time_bound(stored.conditions[1].model_dump(mode="json"))
    assert bound is not None and bound == pytest.approx(0.8)


# --- at run time ------------------------------------------------------------------------------
def test_time_bound_is_max_time_s_and_at_most_the_margin_before_the_hold() -> None:
    def bound(max_time_s: float | None, hold: float | None = None) -> float | None:
        return time_bound({"policy": "bayes_pomcp", "planner": {"max_time_s": max_time_s},
                           "min_decision_time_s": hold})

    assert bound(0.5, 0.6) == pytest.approx(0.4)
    assert bound(None, 3.0) == pytest.approx(2.4)
    assert bound(0.05, 1.0) == 0.05  # a shorter bound stays
    assert bound(None) is None and bound(0.5) == 0.5  # no hold: as configured


def test_a_search_with_no_time_bound_ends_before_the_hold() -> None:
    # without the runtime bound these simulations take seconds on this machine
    settings = {"id": "bayes", "label": "Robot B", "policy": "bayes_pomcp",
                "min_decision_time_s": 0.3,
                "planner": {"n_sims": 100_000, "max_time_s": None, "world_model": "belief"}}
    rules: dict[str, Any] = {}
    game = Game(MAPS["MAP4"], round_params(rules))
    start = game.initial_state()
    request = DecisionRequest(settings=settings, map_name="MAP4", rules=rules,
                              world=tuple(start),
                              human_action=int(game.legal_human_actions(start)[0]),
                              policy_state={}, seed=3)
    decision = compute_decision(request)
    assert decision.n_sims is not None and decision.n_sims < 100_000
    assert decision.seconds < 0.3
