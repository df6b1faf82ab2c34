"""The rules of a study configuration that span several fields (used by ``StudyConfig``).

Each check returns ``Problem``s with the field path, what is wrong and how to fix it, so a
researcher sees every problem of a file at once. Checks against the map library and the
instruments are skipped when those are not known (``None``).
"""

from __future__ import annotations

import math
from collections.abc import Collection, Iterator
from typing import TYPE_CHECKING

from backend.study.config_files import FieldPath, Problem, repeats, suggest
from backend.study.counterbalance import MAX_FULL_PERMUTATION_CONDITIONS

if TYPE_CHECKING:  # config imports this module
    from backend.study.config import ConditionConfig, StudyConfig, WarmupRound

PLANNER_POLICIES = frozenset({"bayes_pomcp", "adv_bayes_pomcp", "pomcp"})
INTERVENTION_STYLES = ("interrupt", "take_control", "interrupt_explain", "take_control_explain")


def study_problems(study: StudyConfig, *, maps: Collection[str] | None,
                   instruments: Collection[str] | None) -> list[Problem]:
    return [*_condition_problems(study), *_pool_problems(study, maps),
            *_warmup_problems(study, maps), *_questionnaire_problems(study, instruments)]


def _condition_problems(study: StudyConfig) -> list[Problem]:
    problems = [Problem(("conditions", i, "id"),
                        f"condition id {cid!r} is already used by conditions.{j}",
                        "give every condition its own id")
                for i, cid, j in repeats([c.id for c in study.conditions])]
    problems += [Problem(("conditions", i, "label"),
                         f"label {label!r} is already used by conditions.{j}",
                         "give every condition its own label: participants tell the robots "
                         "apart (and rank them) by it")
                 for i, label, j in repeats([c.label for c in study.conditions])]
    n = len(study.conditions)
    if study.counterbalance == "full_permutation" and n > MAX_FULL_PERMUTATION_CONDITIONS:
        problems.append(Problem(("counterbalance",),
                                f"full_permutation of {n} conditions has {math.factorial(n)} "
                                "orders, more than a study can fill",
                                "use latin_square (balanced with n or 2n orders)"))
    if study.questionnaires.post_study_ranking and n < 2:
        problems.append(Problem(("questionnaires", "post_study_ranking"),
                                "a ranking needs at least two conditions",
                                "set post_study_ranking: false or add conditions"))
    return problems


def _unknown_map(path: FieldPath, name: str, maps: Collection[str]) -> Problem:
    known = sorted(maps)
    return Problem(path, f"unknown map {name!r}{suggest(name, known)}",
                   f"use a map of the library: {', '.join(known) or 'none loaded'}")


def _pool_problems(study: StudyConfig, maps: Collection[str] | None) -> list[Problem]:
    pool = study.maps.pool
    problems = []
    if maps is not None:
        problems += [_unknown_map(("maps", "pool", i), name, maps)
                     for i, name in enumerate(pool) if name not in maps]
    problems += [Problem(("maps", "pool", i), f"map {name!r} is already listed at maps.pool.{j}",
                         "list each map once (maps.allow_reuse: true replays the pool when it "
                         "is shorter than the main rounds)")
                 for i, name, j in repeats(pool)]
    distinct, needed = len(set(pool)), study.main_round_count
    if distinct < needed and not study.maps.allow_reuse:
        problems.append(Problem(
            ("maps", "pool"),
            f"{needed} main rounds ({len(study.conditions)} conditions x "
            f"{study.rounds_per_condition} each) need {needed} different maps but the pool "
            f"has {distinct}",
            "add maps to maps.pool, lower rounds_per_condition, or set maps.allow_reuse: true"))
    return problems


def _warmup_rounds(study: StudyConfig) -> Iterator[tuple[FieldPath, WarmupRound]]:
    if study.demo is not None:
        yield ("demo",), study.demo
    for i, practice in enumerate(study.practice):
        yield ("practice", i), practice


def _warmup_problems(study: StudyConfig, maps: Collection[str] | None) -> list[Problem]:
    ids = study.condition_ids
    pool = set(study.maps.pool)
    inline: dict[str, tuple[FieldPath, object]] = {}
    problems = []
    for where, warmup in _warmup_rounds(study):
        if maps is not None and warmup.map not in maps:
            problems.append(_unknown_map((*where, "map"), warmup.map, maps))
        elif warmup.map in pool and not study.maps.allow_reuse:
            problems.append(Problem(
                (*where, "map"), f"map {warmup.map!r} is also in maps.pool, so a participant "
                                 "could play it again in a main round",
                "use a map outside maps.pool for demo and practice rounds, or set "
                "maps.allow_reuse: true"))
        ref = warmup.condition
        if isinstance(ref, str):
            if ref not in ids:
                problems.append(Problem(
                    (*where, "condition"), f"no declared condition {ref!r}{suggest(ref, ids)}",
                    f"use one of {', '.join(ids)}, or write an inline condition "
                    "(a mapping with id, label, policy, ...)"))
        elif ref.id in ids:
            problems.append(Problem(
                (*where, "condition", "id"),
                f"inline condition id {ref.id!r} is also a declared condition's id",
                "write just the id to use the declared condition, or rename the inline one"))
        elif ref.id in inline and inline[ref.id][1] != ref:
            # rounds store the condition id, so one id must mean one robot
            first = ".".join(str(p) for p in inline[ref.id][0])
            problems.append(Problem(
                (*where, "condition", "id"),
                f"inline condition {ref.id!r} differs from the one at {first}.condition",
                "give different inline conditions different ids, or make them identical"))
        else:
            inline.setdefault(ref.id, (where, ref))
    return problems


def _questionnaire_problems(study: StudyConfig,
                            instruments: Collection[str] | None) -> list[Problem]:
    problems = []
    known = sorted(instruments) if instruments is not None else []
    q = study.questionnaires
    for field, names in (("pre_study", q.pre_study), ("post_round", q.post_round)):
        if instruments is not None:
            problems += [Problem(("questionnaires", field, i),
                                 f"unknown instrument {name!r}{suggest(name, known)}",
                                 f"use one of {', '.join(known) or 'none loaded'}, or add "
                                 f"instruments/{name}.yaml")
                         for i, name in enumerate(names) if name not in instruments]
        problems += [Problem(("questionnaires", field, i),
                             f"instrument {name!r} is already listed at "
                             f"questionnaires.{field}.{j}", "list each instrument once")
                     for i, name, j in repeats(names)]
    return problems


def policy_problems(c: ConditionConfig) -> list[Problem]:
    """Which policies take a style and which a planner block."""
    styles = ", ".join(INTERVENTION_STYLES)
    problems = []
    if c.policy == "heuristic":
        if c.style is None:
            problems.append(Problem(("style",), "a heuristic condition needs a style",
                                    f"add `style:` with one of {styles}"))
        elif c.style == "no_assist":
            problems.append(Problem(("style",), "no_assist is not an intervention style",
                                    f"use one of {styles}, or `policy: no_assist` without a "
                                    "style for a robot that never intervenes"))
    elif c.style is not None:
        why = ("a robot that never intervenes has no style" if c.policy == "no_assist"
               else "a planner chooses its intervention on every turn")
        problems.append(Problem(("style",), f"{c.policy} takes no style ({why})",
                                "remove `style:`"))
    if c.planner is not None and c.policy not in PLANNER_POLICIES:
        problems.append(Problem(("planner",), f"{c.policy} takes no planner block",
                                "remove `planner:`; only bayes_pomcp, adv_bayes_pomcp and "
                                "pomcp are planners"))
    return problems
