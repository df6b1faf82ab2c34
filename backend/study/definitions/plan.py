"""A participant's pages, fixed when they enter: the flow's state machine is a list and an index.

consent -> pre-study questionnaires -> instructions -> comprehension check -> [transition]
demo round -> [transition] practice rounds -> [transition] (main round -> post-round
questionnaires) x N -> post-study ranking -> debriefing -> completion. A transition page comes
before the demo, the practice and the main rounds when the config gives one, and before the
first main round with each robot (``transitions.new_robot``); the ranking lists the robots in a
random order of the participant's own.

Every page is a small JSON-able dict, stored on the participant, so the server always knows
where a participant is and a restart or another worker continues from the same place.
"""

from __future__ import annotations

import random
from collections.abc import Sequence
from typing import Any

from backend.study.definitions.interludes import PageText
from backend.study.definitions.study import StudyConfig

Page = dict[str, Any]


def _transition(name: str, text: PageText | None, *, robot: str | None = None,
                title: str | None = None, paragraphs: Sequence[str] = ()) -> Page | None:
    if text is None and not paragraphs:
        return None
    shown = [*([text.text] if text is not None else []), *paragraphs]
    return {"kind": "transition", "name": name, "robot": robot,
            "title": text.title if text is not None else title, "paragraphs": shown}


def build_plan(config: StudyConfig, condition_order: Sequence[str],
               map_order: Sequence[str], rng: random.Random) -> list[Page]:
    pages: list[Page] = [{"kind": "consent"}]
    for instrument in config.questionnaires.pre_study:
        pages.append(_questionnaire(config, instrument, "pre_study", None, None))
    pages.append({"kind": "instructions"})
    if config.comprehension is not None:
        pages.append({"kind": "comprehension", "instrument": config.comprehension.instrument})
    transitions = config.transitions

    def add_page(page: Page | None) -> None:
        if page is not None:
            pages.append(page)

    round_index = 0

    def add_round(kind: str, map_name: str, condition: str, main_index: int | None) -> None:
        nonlocal round_index
        pages.append({"kind": "round", "round_kind": kind, "round_index": round_index,
                      "main_index": main_index, "map": map_name, "condition": condition})
        round_index += 1

    if config.demo is not None:
        add_page(_transition("before_demo", transitions.before_demo))
        add_round("demo", config.demo.map, config.demo.condition_id, None)
    if config.practice:
        add_page(_transition("before_practice", transitions.before_practice))
    for practice in config.practice:
        add_round("practice", practice.map, practice.condition_id, None)
    main_index = 0
    met: set[str] = set()
    for condition in condition_order:
        for _ in range(config.rounds_per_condition):
            index = round_index
            add_page(_before_main_round(config, condition, first=main_index == 0, met=met))
            add_round("main", map_order[main_index], condition, main_index)
            for instrument in config.questionnaires.post_round:
                pages.append(_questionnaire(config, instrument, f"round_{index}", index,
                                            main_index))
            main_index += 1
    if config.questionnaires.post_study_ranking and len(set(condition_order)) > 1:
        robots = list(dict.fromkeys(condition_order))
        # the order shown first is the participant's own, so no robot gains from coming first
        start = rng.sample(robots, len(robots))
        pages.append({"kind": "ranking", "conditions": start})
    if config.debrief is not None:
        pages.append({"kind": "debrief"})
    pages.append({"kind": "complete"})
    return pages


def _before_main_round(config: StudyConfig, condition: str, *, first: bool,
                       met: set[str]) -> Page | None:
    """The page before a main round: ``before_main`` before the first, and the new robot's
    introduction before the first round with each robot (on one page when both apply)."""
    transitions = config.transitions
    robot = None
    paragraphs: list[str] = []
    title = None
    if condition not in met:
        met.add(condition)
        if transitions.new_robot is not None:
            robot = condition
            title, text = transitions.new_robot.for_robot(config.condition(condition).label)
            paragraphs.append(text)
    if first:
        return _transition("before_main", transitions.before_main, robot=robot, title=title,
                           paragraphs=paragraphs)
    return _transition("new_robot", None, robot=robot, title=title, paragraphs=paragraphs)


def _questionnaire(config: StudyConfig, instrument: str, context: str, round_index: int | None,
                   main_index: int | None) -> Page:
    """A questionnaire page with the attention checks the config puts into it."""
    round_number = main_index + 1 if main_index is not None else None
    checks = [c.id for c in config.attention_checks.items
              if c.instrument == instrument and c.round == round_number]
    return {"kind": "questionnaire", "instrument": instrument, "context": context,
            "round_index": round_index, "attention_checks": checks}


def progress(plan: Sequence[Page], page_index: int) -> dict[str, Any]:
    """"Round 3 of 10" and how far through the whole study the participant is."""
    mains = [p for p in plan if p["kind"] == "round" and p["round_kind"] == "main"]
    done_mains = sum(1 for p in plan[:page_index] if p["kind"] == "round"
                     and p["round_kind"] == "main")
    page = plan[min(page_index, len(plan) - 1)]
    current = page.get("main_index") if page["kind"] == "round" else None
    return {"page": page_index + 1, "pages": len(plan),
            "main_round": (current + 1) if current is not None else None,
            "main_rounds": len(mains), "main_rounds_done": done_mains}
