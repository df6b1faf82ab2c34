"""The checks a study may set: a comprehension check after the instructions and attention
checks placed inside questionnaires.

* ``comprehension:`` names an instrument whose items are single-choice questions, each with
  the ``correct`` option and the ``instructions`` section to show again after a wrong answer
  (``instruments.INSTRUCTION_SECTIONS``). A participant has ``max_attempts`` tries; when they
  are used up, ``on_fail`` ends the participation (``failed_checks`` or ``screened_out``) or
  lets it go on with the failure recorded (``continue``).
* ``attention_checks:`` lists instructed-response items ("please choose *Strongly disagree*"),
  each put into one questionnaire page (``instrument`` and ``round``, the main round after
  which it is asked, 1-based; none for a pre-study questionnaire) before its ``position``-th
  item. An item takes the answer format of the instrument's item ``like`` (default the first).
  Failures are recorded; from ``fail_after`` failures on, ``on_fail`` applies (``flag``: the
  data is only marked; Prolific's policy allows rejecting only after two failed checks).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Annotated, Literal

from pydantic import Field

from backend.study.definitions.files import FieldPath, Problem, repeats, suggest
from backend.study.definitions.instruments import (
    Instrument,
    Item,
    LikertItem,
    SemanticDifferentialItem,
    SingleChoiceItem,
    TextItem,
)
from backend.study.definitions.sections import _Frozen

# Prolific's guidance: a study of this length or longer should carry at least two checks
ATTENTION_CHECK_MINUTES = 5

Identifier = Annotated[str, Field(pattern=r"^[a-z0-9_]+$", max_length=60,
                                  description="lower-case letters, digits and '_'")]


class ComprehensionConfig(_Frozen):
    instrument: Identifier
    max_attempts: int = Field(default=3, ge=1, le=10)
    on_fail: Literal["failed_checks", "screened_out", "continue"] = "failed_checks"


class AttentionItem(_Frozen):
    id: Identifier
    instrument: Identifier
    round: int | None = Field(default=None, ge=1, description="after main round N; none: "
                              "the pre-study questionnaire")
    position: int | None = Field(default=None, ge=1, description="before the N-th item; "
                                 "none: last")
    text: Annotated[str, Field(min_length=1, max_length=500)]
    answer: Annotated[str, Field(min_length=1, max_length=100)] | int
    like: Identifier | None = None


class AttentionChecksConfig(_Frozen):
    items: tuple[AttentionItem, ...] = ()
    fail_after: int = Field(default=2, ge=1, le=20)
    on_fail: Literal["flag", "failed_checks", "screened_out"] = "flag"


def attention_item(check: AttentionItem, instrument: Instrument) -> Item:
    """The check as an item of ``instrument``: the answer format of its ``like`` item."""
    model = instrument.item(check.like) if check.like else instrument.items[0]
    update: dict[str, object] = {"id": check.id, "text": check.text, "required": True}
    if isinstance(model, LikertItem | SemanticDifferentialItem):
        update["reverse"] = False  # scored as answered: the check is about the answer itself
    if isinstance(model, SingleChoiceItem):
        update["correct"], update["instructions"] = None, None
    return model.model_copy(update=update)


def with_checks(instrument: Instrument, checks: tuple[AttentionItem, ...]) -> Instrument:
    """``instrument`` as a participant sees it with attention checks put in."""
    items = list(instrument.items)
    for check in sorted(checks, key=lambda c: -(c.position or len(items) + 1)):
        at = min((check.position or len(items) + 1) - 1, len(items))
        items.insert(at, attention_item(check, instrument))
    return instrument.model_copy(update={"items": tuple(items)})


def passes(check: AttentionItem, raw_answer: str | None) -> bool:
    return raw_answer is not None and raw_answer.strip() == str(check.answer)


# --- rules (StudyConfig runs them with the instruments when they are known) ------------------
def comprehension_problems(config: ComprehensionConfig | None,
                           instruments: Mapping[str, Instrument] | None) -> list[Problem]:
    if config is None or instruments is None:
        return []
    where: FieldPath = ("comprehension", "instrument")
    instrument = instruments.get(config.instrument)
    if instrument is None:
        return [Problem(where, f"unknown instrument {config.instrument!r}"
                        f"{suggest(config.instrument, sorted(instruments))}",
                        f"add instruments/{config.instrument}.yaml with single_choice items "
                        "that name their correct option")]
    problems = []
    for i, item in enumerate(instrument.items):
        if not isinstance(item, SingleChoiceItem) or item.correct is None:
            problems.append(Problem(where, f"item {item.id!r} of {instrument.id} has no correct "
                                    "answer", f"make items.{i} a single_choice item with "
                                    "`correct:` naming one of its option values"))
        elif not item.required:
            problems.append(Problem(where, f"item {item.id!r} of {instrument.id} is optional",
                                    f"remove `required: false` from items.{i}: every "
                                    "question of a comprehension check needs an answer"))
    return problems


def attention_problems(study_rounds: int, config: AttentionChecksConfig,
                       used: Mapping[str, tuple[bool, bool]],
                       instruments: Mapping[str, Instrument] | None) -> list[Problem]:
    """``used`` maps an instrument id to (asked before the study, asked after main rounds)."""
    problems = [Problem(("attention_checks", "items", i, "id"),
                        f"id {cid!r} is already used by attention_checks.items.{j}",
                        "give every check its own id")
                for i, cid, j in repeats([c.id for c in config.items])]
    for i, check in enumerate(config.items):
        where: FieldPath = ("attention_checks", "items", i)
        pre, post = used.get(check.instrument, (False, False))
        if check.round is None and not pre:
            problems.append(Problem((*where, "instrument"), f"{check.instrument!r} is not a "
                                    "pre-study questionnaire of this study",
                                    "name one of questionnaires.pre_study, or give `round:` "
                                    "for a post-round questionnaire"))
            continue
        if check.round is not None and (not post or check.round > study_rounds):
            problems.append(Problem((*where, "round"), f"there is no {check.instrument} "
                                    f"questionnaire after main round {check.round}",
                                    f"name one of questionnaires.post_round and a round from 1 "
                                    f"to {study_rounds}"))
            continue
        if instruments is None or check.instrument not in instruments:
            continue
        problems += _fits_instrument(where, check, instruments[check.instrument])
    return problems


def _fits_instrument(where: FieldPath, check: AttentionItem,
                     instrument: Instrument) -> list[Problem]:
    ids = [item.id for item in instrument.items]
    if check.id in ids:
        return [Problem((*where, "id"), f"{instrument.id} already has an item {check.id!r}",
                        "give the check an id of its own")]
    if check.like is not None and check.like not in ids:
        return [Problem((*where, "like"), f"{instrument.id} has no item {check.like!r}"
                        f"{suggest(check.like, ids)}", f"use one of {', '.join(ids)}")]
    if check.position is not None and check.position > len(ids) + 1:
        return [Problem((*where, "position"), f"{instrument.id} has {len(ids)} items",
                        f"use a position from 1 to {len(ids) + 1}")]
    item = attention_item(check, instrument)
    if isinstance(item, TextItem):
        return [Problem((*where, "like"), "a text item cannot check an answer",
                        "model the check on a scale or choice item")]
    answer = str(check.answer)
    if isinstance(item, LikertItem | SemanticDifferentialItem):
        valid = [str(p) for p in range(1, item.points + 1)]
    elif isinstance(item, SingleChoiceItem):
        valid = list(item.values)
    else:
        return []  # a number item: any number in range is an answer
    if answer not in valid:
        return [Problem((*where, "answer"), f"{answer!r} is not an answer of the item it is "
                        "modelled on", f"use one of {', '.join(valid)}")]
    return []


def attention_warnings(estimated_minutes: int, config: AttentionChecksConfig) -> list[str]:
    if estimated_minutes >= ATTENTION_CHECK_MINUTES and len(config.items) < 2:
        return [f"attention_checks: {len(config.items)} check(s) in a study of "
                f"{estimated_minutes} minutes; Prolific expects at least two in studies of "
                f"{ATTENTION_CHECK_MINUTES} minutes or more (add items to attention_checks)"]
    return []
