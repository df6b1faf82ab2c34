"""Questionnaire instruments as data (``study_config/instruments/<id>.yaml``) and answer checking.

An instrument is a titled list of items. Item types:

* ``likert``: ``points`` (2..11) and ``anchors``: one label per point, or exactly two end labels;
* ``semantic_differential``: ``points`` between a ``left`` and a ``right`` label;
* ``single_choice``: ``options``, each ``{value, label}``; in a comprehension check also
  ``correct`` (the right value) and ``instructions`` (the section to show again);
* ``number``: ``min``, ``max`` and ``integer``;
* ``text``: ``max_length`` (default 2000).

Every item has ``id``, ``text`` and ``required`` (default true); the two scale types also have
``reverse`` (default false): a reverse-keyed item is scored ``points + 1 - answer``.

``validate_answers`` checks a whole submission and reports every bad item at once, so a form
can mark all of them in one round trip.
"""

from __future__ import annotations

import hashlib
import hmac
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal, Self, get_args

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from backend.study.definitions.files import (
    PathArg,
    Problem,
    parse_yaml,
    raise_problems,
    read_text,
    repeats,
    rules_error,
    validation_problems,
)
from backend.study.errors import AnswersInvalid, ConfigError

Identifier = Annotated[str, Field(pattern=r"^[a-z0-9_]+$",
                                  description="lower-case letters, digits and '_'")]
Label = Annotated[str, Field(min_length=1)]
# the sections of the instructions page (frontend/templates/instructions.html: id="how-<name>")
InstructionSection = Literal["goal", "cells", "ice", "controls", "sensor", "robot", "score",
                             "next"]
INSTRUCTION_SECTIONS: tuple[str, ...] = get_args(InstructionSection)


class _Frozen(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class _ItemBase(_Frozen):
    id: Identifier
    text: Label
    required: bool = True


class _ScaleItem(_ItemBase):
    points: int = Field(ge=2, le=11, description="2 to 11 scale points")
    reverse: bool = False

    def score(self, value: int) -> int:
        return self.points + 1 - value if self.reverse else value


class LikertItem(_ScaleItem):
    type: Literal["likert"]
    anchors: tuple[Label, ...] = Field(min_length=2)

    @model_validator(mode="after")
    def _anchors_fit_points(self) -> Self:
        if len(self.anchors) not in (2, self.points):
            raise rules_error([Problem(
                ("anchors",), f"{len(self.anchors)} anchors for a {self.points}-point scale",
                f"give {self.points} labels (one per point) or exactly two end labels")])
        return self


class SemanticDifferentialItem(_ScaleItem):
    type: Literal["semantic_differential"]
    left: Label
    right: Label


class ChoiceOption(_Frozen):
    value: Annotated[str, Field(min_length=1, max_length=100)]
    label: Label


class SingleChoiceItem(_ItemBase):
    type: Literal["single_choice"]
    options: tuple[ChoiceOption, ...] = Field(min_length=2)
    # a comprehension question's right option, and the instructions to show after a wrong one
    correct: str | None = None
    instructions: InstructionSection | None = None

    @model_validator(mode="after")
    def _values_unique(self) -> Self:
        problems = [Problem(("options", i, "value"),
                            f"value {value!r} is already used by options.{j}",
                            "give every option its own value")
                    for i, value, j in repeats(self.values)]
        if self.correct is not None and self.correct not in self.values:
            problems.append(Problem(("correct",), f"{self.correct!r} is not an option value",
                                    f"use one of {', '.join(self.values)}"))
        if problems:
            raise rules_error(problems)
        return self

    @property
    def values(self) -> tuple[str, ...]:
        return tuple(o.value for o in self.options)


class NumberItem(_ItemBase):
    type: Literal["number"]
    min: float = Field(allow_inf_nan=False)
    max: float = Field(allow_inf_nan=False)
    integer: bool = False

    @model_validator(mode="after")
    def _range_not_empty(self) -> Self:
        if self.min > self.max:
            raise rules_error([Problem(("max",), f"max {self.max:g} is below min {self.min:g}",
                                       "swap min and max")])
        return self


class TextItem(_ItemBase):
    type: Literal["text"]
    max_length: int = Field(default=2000, ge=1, le=100_000)


Item = Annotated[LikertItem | SemanticDifferentialItem | SingleChoiceItem | NumberItem | TextItem,
                 Field(discriminator="type")]
ITEM_TYPES = ("likert", "semantic_differential", "single_choice", "number", "text")


class Instrument(_Frozen):
    id: Identifier
    title: Label
    instructions: str = ""
    scale_name: str | None = None  # the published scale it comes from, for exports and papers
    items: tuple[Item, ...] = Field(min_length=1)

    @model_validator(mode="after")
    def _item_ids_unique(self) -> Self:
        problems = [Problem(("items", i, "id"), f"item id {item_id!r} is already used by items.{j}",
                            "give every item its own id")
                    for i, item_id, j in repeats([item.id for item in self.items])]
        if problems:
            raise rules_error(problems)
        return self

    def item(self, item_id: str) -> Item:
        for item in self.items:
            if item.id == item_id:
                return item
        raise KeyError(item_id)


# --- loading ---------------------------------------------------------------------------------
def parse_instrument(text: str, source: str) -> Instrument:
    doc = parse_yaml(text, source)
    if doc.data is None:
        raise_problems(source, [Problem((), "the file is empty",
                                        "write id, title and items (see trust.yaml)")])
    try:
        return Instrument.model_validate(doc.data)
    except ValidationError as exc:
        problems = [_reverse_hint(p) for p in validation_problems(exc, Instrument)]
        raise_problems(source, problems, doc.root)


def _reverse_hint(problem: Problem) -> Problem:
    if problem.path[-1:] == ("reverse",) and problem.problem == "unknown field":
        return problem._replace(fix="remove `reverse`: only likert and semantic_differential "
                                    "items are reverse-scored")
    return problem


def load_instrument(path: PathArg) -> Instrument:
    """One instrument file; its ``id`` must equal the file name without ``.yaml``."""
    p = Path(path)
    instrument = parse_instrument(read_text(p, "instrument"), str(p))
    if instrument.id != p.stem:
        raise ConfigError(f"{p}: id: {instrument.id!r} differs from the file name {p.stem!r}. "
                          f"Fix: rename the file to {instrument.id}.yaml or set `id: {p.stem}`")
    return instrument


def load_instruments(directory: PathArg) -> dict[str, Instrument]:
    """Every ``*.yaml``/``*.yml`` instrument in ``directory`` keyed by id. Problems in several
    files are reported together."""
    folder = Path(directory)
    if not folder.is_dir():
        raise ConfigError(f"{folder}: not a directory of instrument files. "
                          "Fix: create it or point to the folder holding <id>.yaml files")
    found: dict[str, Instrument] = {}
    errors: list[str] = []
    for path in sorted([*folder.glob("*.yaml"), *folder.glob("*.yml")]):
        try:
            instrument = load_instrument(path)
        except ConfigError as exc:
            errors.append(exc.message)
            continue
        if instrument.id in found:  # x.yaml and x.yml
            errors.append(f"{path}: id: {instrument.id!r} is defined twice. "
                          "Fix: keep one of the two files")
        found[instrument.id] = instrument
    if errors:
        raise ConfigError("\n".join(errors), detail={"problems": errors})
    return found


# --- answers ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class ValidAnswer:
    """One accepted answer: ``raw`` as text (for storage), ``numeric`` for scale and number
    items, ``scored`` the value analyses use (reverse-keyed items already reversed)."""

    raw: str
    numeric: float | None
    scored: float | None


class _Bad(Exception):
    """One item's answer is invalid (internal: collected into AnswersInvalid)."""


def validate_answers(instrument: Instrument, answers: Mapping[str, Any]) -> dict[str, ValidAnswer]:
    """Check a submission. Unanswered optional items are left out of the result."""
    errors: dict[str, str] = {}
    valid: dict[str, ValidAnswer] = {}
    known = {item.id for item in instrument.items}
    for key in answers:
        if key not in known:
            errors[str(key)] = f"not an item of the {instrument.id} questionnaire"
    for item in instrument.items:
        value = answers.get(item.id)
        if _is_blank(value):
            if item.required:
                errors[item.id] = "an answer is required"
            continue
        try:
            valid[item.id] = _check_item(item, value)
        except _Bad as exc:
            errors[item.id] = str(exc)
    if errors:
        raise AnswersInvalid(f"{len(errors)} answer(s) to {instrument.id} are invalid",
                             detail=errors)
    return valid


def _is_blank(value: Any) -> bool:
    return value is None or (isinstance(value, str) and not value.strip())


def _check_item(item: Item, value: Any) -> ValidAnswer:
    if isinstance(item, LikertItem | SemanticDifferentialItem):
        point = _whole_number(value, f"a whole number from 1 to {item.points}")
        if not 1 <= point <= item.points:
            raise _Bad(f"must be between 1 and {item.points}, got {point}")
        return ValidAnswer(str(point), float(point), float(item.score(point)))
    if isinstance(item, SingleChoiceItem):
        choice = str(value) if isinstance(value, int) and not isinstance(value, bool) else value
        if not isinstance(choice, str) or choice not in item.values:
            raise _Bad(f"{value!r} is not one of the options ({', '.join(item.values)})")
        return ValidAnswer(choice, None, None)
    if isinstance(item, NumberItem):
        number = _number(value)
        if item.integer and not number.is_integer():
            raise _Bad(f"must be a whole number, got {number:g}")
        if not item.min <= number <= item.max:
            raise _Bad(f"must be between {item.min:g} and {item.max:g}, got {number:g}")
        raw = str(int(number)) if number.is_integer() else repr(number)
        return ValidAnswer(raw, number, number)
    if not isinstance(value, str):
        raise _Bad("must be text")
    text = value.strip()
    if "\x00" in text:  # PostgreSQL cannot store it, and no keyboard types it
        raise _Bad("must not contain the NUL character")
    if len(text) > item.max_length:
        raise _Bad(f"is {len(text)} characters long; at most {item.max_length} are allowed")
    return ValidAnswer(text, None, None)


def _number(value: Any) -> float:
    # bool is an int subclass: a checkbox value must not pass as the number 1
    if isinstance(value, bool):
        raise _Bad("must be a number")
    if isinstance(value, int | float):
        try:
            number = float(value)
        except OverflowError:  # an integer beyond every float, e.g. 10**400
            raise _Bad("must be a number of a sensible size") from None
    elif isinstance(value, str):
        try:
            number = float(value.strip())
        except ValueError:
            raise _Bad(f"must be a number, got {value!r}") from None
    else:
        raise _Bad("must be a number")
    if not math.isfinite(number):
        raise _Bad("must be a finite number")
    return number


def _whole_number(value: Any, expected: str) -> int:
    try:
        number = _number(value)
    except _Bad:
        raise _Bad(f"must be {expected}, got {value!r}") from None
    if not number.is_integer():
        raise _Bad(f"must be {expected}, got {number:g}")
    return int(number)


def ranking_keys(participant_secret: str, start_order: Sequence[str]) -> dict[str, str]:
    """The opaque keys a ranking page shows for its robots, key -> condition id, in the page's
    start order. A key is an HMAC of the robot's start position keyed by a value the browser
    never sees (the participant's public id): different for every participant, and it holds
    nothing about the condition. Derived, not stored, so every worker computes the same keys."""
    secret = participant_secret.encode()
    return {"r" + hmac.new(secret, f"ranking:{position}".encode(), hashlib.sha256)
            .hexdigest()[:16]: condition
            for position, condition in enumerate(dict.fromkeys(start_order), start=1)}


def validate_ranking(answer: Sequence[str], keys: Mapping[str, str]) -> list[str]:
    """A complete preference ranking, best first: every key of ``keys`` (``ranking_keys``)
    exactly once. Returns the condition ids in that order. Errors name only the page's keys
    (under ``ranking``: entries that are none of them, never echoed), so a refusal tells the
    participant nothing about the conditions."""
    if isinstance(answer, str) or not isinstance(answer, Sequence):
        raise AnswersInvalid("the ranking must be a list of the robots' keys",
                             detail={"ranking": "expected a list of the page's robot keys, "
                                                "best first"})
    errors: dict[str, str] = {}
    seen: set[str] = set()
    unknown = 0
    for entry in answer:
        if not isinstance(entry, str) or entry not in keys:
            unknown += 1
        elif entry in seen:
            errors[entry] = "ranked more than once (ties are not allowed)"
        seen.add(str(entry))
    for key in keys:
        if key not in seen:
            errors[key] = "not ranked"
    if unknown:
        errors["ranking"] = (f"{unknown} of the entries {'is' if unknown == 1 else 'are'} not "
                             "a robot on this page")
    if errors:
        raise AnswersInvalid("the ranking must list every robot on the page exactly once",
                             detail=errors)
    return [keys[entry] for entry in answer]
