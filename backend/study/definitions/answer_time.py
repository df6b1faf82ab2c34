"""Equal decision time: one answer time for every robot of a study, and searches that end a
safety margin before it.

With ``min_decision_time_s`` every robot's answer is held until that long after the move
arrived. That hides a robot's speed only if every main-round condition waits for the same
time and no search runs past it: a planner whose search ended at the answer time (or later)
answered later than the heuristic, every time. So a planner's search must end
``search_margin_s(hold)`` before the answer time: the larger of 0.2 s and a fifth of the hold.
The margin covers what comes on top of the search: handing the request to a worker, restoring
the robot's memory, freeing the search tree and handing the answer back (about 10-150 ms
measured for a 0.1-0.5 s search here), with room for a busy machine.

An explicit ``planner.max_time_s`` beyond that point is refused; an unset one (the default,
or ``null``) is bounded to it at run time (``decisions.engine.time_bound``).
"""

from __future__ import annotations

from collections.abc import Sequence

from backend.study.definitions.files import FieldPath, Problem
from backend.study.definitions.sections import ConditionConfig

MARGIN_S = 0.2
MARGIN_SHARE = 0.2
MIN_SEARCH_S = 0.05  # the shortest search worth running: a hold must leave at least this
EPSILON_S = 1e-9  # 0.8 is not above 1.0 - 0.2, whatever the floating point says


def search_margin_s(hold_s: float) -> float:
    """How long before the answer time a search must end."""
    return max(MARGIN_S, MARGIN_SHARE * hold_s)


def search_deadline_s(hold_s: float) -> float:
    """When a search must end, counted from the move's arrival (may be too short to search:
    validation refuses such a hold for a planner)."""
    return hold_s - search_margin_s(hold_s)


def _ids(conditions: Sequence[ConditionConfig]) -> str:
    return ", ".join(c.id for c in conditions)


def _seconds(value: float | None) -> str:
    return "no hold" if value is None else f"{value:g} s"


def equal_hold_problems(conditions: Sequence[ConditionConfig]) -> list[Problem]:
    """Once one main-round condition holds its answers, all hold them for the same time (the
    longest one given, which the capacity figures also use)."""
    holds = {c.min_decision_time_s for c in conditions}
    if len(holds) < 2:
        return []
    common = max(h for h in holds if h is not None)
    alike = [c for c in conditions if c.min_decision_time_s == common]
    return [Problem(("conditions", i, "min_decision_time_s"),
                    f"{c.id} answers after {_seconds(c.min_decision_time_s)} but "
                    f"{_ids(alike)} after {common:g} s: a participant could tell the robots "
                    "apart by how long they take to answer",
                    f"give every condition min_decision_time_s: {common:g}")
            for i, c in enumerate(conditions) if c.min_decision_time_s != common]


def search_bound_problems(where: FieldPath, c: ConditionConfig) -> list[Problem]:
    """A planner condition with a hold: its search must end a margin before the answer."""
    hold = c.min_decision_time_s
    if hold is None or c.planner is None:
        return []
    margin, deadline = search_margin_s(hold), search_deadline_s(hold)
    if deadline < MIN_SEARCH_S - EPSILON_S:
        return [Problem((*where, "min_decision_time_s"),
                        f"{hold:g} s leaves {c.policy} no time to search (a search must end "
                        f"{margin:g} s before the answer time)",
                        f"set min_decision_time_s to at least {MARGIN_S + MIN_SEARCH_S:g} for "
                        "every condition, or use a robot that does not search")]
    bound = c.planner.max_time_s
    if "max_time_s" in c.planner.model_fields_set and bound is not None \
            and bound > deadline + EPSILON_S:
        return [Problem((*where, "planner", "max_time_s"),
                        f"a {bound:g} s search ends too close to the {hold:g} s answer time "
                        f"(it must end {margin:g} s before it, by {deadline:g} s): the robot "
                        "would answer later than the others",
                        f"set max_time_s to at most {deadline:g}, or remove it (the search is "
                        f"then bounded to {deadline:g} s)")]
    return []
