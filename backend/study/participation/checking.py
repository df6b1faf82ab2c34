"""The comprehension check and the attention checks, as a participant meets them.

What a participant did is kept in ``Participant.checks``::

    {"comprehension": {"attempts": 2, "wrong": [], "passed": true},
     "attention": {"failed": ["attention_2"], "passed": ["attention_1"]}}

and every answer is stored like any questionnaire answer (comprehension tries as contexts
``attempt_1``, ``attempt_2``, ...; a check item under its own id in the questionnaire it was
put into), so the export shows each one.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from backend.db.models import Participant
from backend.study.definitions.checks import AttentionItem, passes, with_checks
from backend.study.definitions.instruments import (
    INSTRUCTION_SECTIONS,
    Instrument,
    SingleChoiceItem,
    ValidAnswer,
)
from backend.study.participation.common import StudyContext

# what a participant is never sent: the right answers
_PRIVATE_ITEM_FIELDS = ("correct",)


def shown_instrument(ctx: StudyContext, page: Mapping[str, Any]) -> Instrument:
    """The questionnaire of ``page`` with the attention checks the plan put into it."""
    instrument = ctx.instruments[page["instrument"]]
    checks = _checks_of(ctx, page)
    return with_checks(instrument, checks) if checks else instrument


def public_instrument(instrument: Instrument) -> dict[str, Any]:
    """The instrument as the browser gets it: no right answers."""
    body = instrument.model_dump(mode="json")
    for item in body["items"]:
        for field in _PRIVATE_ITEM_FIELDS:
            item.pop(field, None)
    return body


def _checks_of(ctx: StudyContext, page: Mapping[str, Any]) -> tuple[AttentionItem, ...]:
    wanted = set(page.get("attention_checks") or ())
    return tuple(c for c in ctx.config.attention_checks.items if c.id in wanted)


def attention_outcome(ctx: StudyContext, participant: Participant, page: Mapping[str, Any],
                      answers: Mapping[str, ValidAnswer]) -> str | None:
    """Record the page's attention checks; the status to end with when the failures reach
    ``fail_after`` and the study does more than flag them (else None)."""
    checks = _checks_of(ctx, page)
    if not checks:
        return None
    state = dict(participant.checks or {})
    record = {"failed": list(state.get("attention", {}).get("failed", [])),
              "passed": list(state.get("attention", {}).get("passed", []))}
    for check in checks:
        answer = answers.get(check.id)
        record["passed" if passes(check, answer.raw if answer else None) else "failed"].append(
            check.id)
    participant.checks = {**state, "attention": record}
    settings = ctx.config.attention_checks
    if settings.on_fail != "flag" and len(record["failed"]) >= settings.fail_after:
        return settings.on_fail
    return None


def comprehension_page(ctx: StudyContext, participant: Participant,
                       page: Mapping[str, Any]) -> dict[str, Any]:
    """The comprehension page: its questions, the try it is, and after a wrong try which
    questions were wrong and which instruction sections to read again."""
    instrument = ctx.instruments[page["instrument"]]
    state = (participant.checks or {}).get("comprehension", {})
    config = ctx.config.comprehension
    allowed = config.max_attempts if config is not None else 1
    wrong = list(state.get("wrong", []))
    sections = []
    for item in instrument.items:
        if item.id in wrong and isinstance(item, SingleChoiceItem) and item.instructions:
            sections.append(item.instructions)
    return {"instrument": public_instrument(instrument),
            "attempt": int(state.get("attempts", 0)) + 1, "attempts_allowed": allowed,
            "wrong": wrong,
            "review_sections": [s for s in INSTRUCTION_SECTIONS if s in sections]}


def grade_comprehension(ctx: StudyContext, participant: Participant, instrument: Instrument,
                        answers: Mapping[str, ValidAnswer]) -> tuple[int, list[str], str]:
    """Record a try: (its number, the questions answered wrong, what happens next: "advance",
    "retry", or the status to end with)."""
    # an unanswered question counts as wrong (config validation requires every one anyway)
    wrong = [item.id for item in instrument.items if isinstance(item, SingleChoiceItem)
             and (item.id not in answers or answers[item.id].raw != item.correct)]
    state = dict(participant.checks or {})
    attempt = int(state.get("comprehension", {}).get("attempts", 0)) + 1
    participant.checks = {**state, "comprehension": {"attempts": attempt, "wrong": wrong,
                                                      "passed": not wrong}}
    config = ctx.config.comprehension
    if not wrong:
        return attempt, wrong, "advance"
    if config is None or attempt < config.max_attempts:
        return attempt, wrong, "retry"
    return attempt, wrong, "advance" if config.on_fail == "continue" else config.on_fail
