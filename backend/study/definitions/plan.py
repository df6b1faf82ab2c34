"""A participant's pages, fixed when they enter: the flow's state machine is a list and an index.

consent -> pre-study questionnaires -> instructions -> demo round -> practice rounds ->
(main round -> post-round questionnaires) x N -> post-study ranking -> completion.

Every page is a small JSON-able dict, stored on the participant, so the server always knows
where a participant is and a restart or another worker continues from the same place.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from backend.study.definitions.study import StudyConfig

Page = dict[str, Any]


def build_plan(config: StudyConfig, condition_order: Sequence[str],
               map_order: Sequence[str]) -> list[Page]:
    pages: list[Page] = [{"kind": "consent"}]
    for instrument in config.questionnaires.pre_study:
        pages.append({"kind": "questionnaire", "instrument": instrument, "context": "pre_study",
                      "round_index": None})
    pages.append({"kind": "instructions"})
    round_index = 0

    def add_round(kind: str, map_name: str, condition: str, main_index: int | None) -> None:
        nonlocal round_index
        pages.append({"kind": "round", "round_kind": kind, "round_index": round_index,
                      "main_index": main_index, "map": map_name, "condition": condition})
        round_index += 1

    if config.demo is not None:
        add_round("demo", config.demo.map, config.demo.condition_id, None)
    for practice in config.practice:
        add_round("practice", practice.map, practice.condition_id, None)
    main_index = 0
    for condition in condition_order:
        for _ in range(config.rounds_per_condition):
            index = round_index
            add_round("main", map_order[main_index], condition, main_index)
            for instrument in config.questionnaires.post_round:
                pages.append({"kind": "questionnaire", "instrument": instrument,
                              "context": f"round_{index}", "round_index": index})
            main_index += 1
    if config.questionnaires.post_study_ranking and len(set(condition_order)) > 1:
        pages.append({"kind": "ranking", "conditions": list(dict.fromkeys(condition_order))})
    pages.append({"kind": "complete"})
    return pages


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
