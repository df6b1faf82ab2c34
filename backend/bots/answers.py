"""Valid but random questionnaire answers, rankings and comprehension-check tries, from the
definitions in the page JSON.

A bot reads the instrument exactly as the browser does (``page["instrument"]``: items with
``type``, ``points``, ``options``, ``min``/``max``/``integer``, ``max_length``, ``required``) and
answers every required item with a value the server accepts. All draws come from the
``random.Random`` passed in, so a seeded bot answers the same way on every run.
"""

from __future__ import annotations

import math
import random
from collections.abc import Collection, Mapping, Sequence
from typing import Any

OPTIONAL_ANSWER_SHARE = 0.5  # bots leave some optional items blank, as people do
PHRASES = ("no comment", "it was fine", "the robot helped", "hard to say", "ok")


class UnknownItemType(ValueError):
    """The instrument has an item type this bot cannot answer (a newer server)."""


def random_answers(instrument: Mapping[str, Any], rng: random.Random) -> dict[str, Any]:
    """One answer per required item (and about half of the optional ones)."""
    answers: dict[str, Any] = {}
    for item in instrument["items"]:
        # one draw per item, whether it is optional or not, so an instrument's answers to its
        # later items do not depend on which earlier items are optional
        skip = rng.random() >= OPTIONAL_ANSWER_SHARE
        if not item.get("required", True) and skip:
            continue
        answers[item["id"]] = _answer(item, rng)
    return answers


def _answer(item: Mapping[str, Any], rng: random.Random) -> Any:
    kind = item["type"]
    if kind in ("likert", "semantic_differential"):
        return rng.randint(1, int(item["points"]))
    if kind == "single_choice":
        return rng.choice(item["options"])["value"]
    if kind == "number":
        return _number(item, rng)
    if kind == "text":
        phrase = rng.choice(PHRASES)
        return phrase[: int(item.get("max_length") or len(phrase))]
    raise UnknownItemType(f"item {item.get('id')!r} has type {kind!r}, which the bots do not "
                          "know how to answer")


def _number(item: Mapping[str, Any], rng: random.Random) -> int | float:
    low, high = float(item["min"]), float(item["max"])
    if item.get("integer"):
        first, last = math.ceil(low), math.floor(high)
        if first > last:  # a range holding no whole number: the server refuses any answer
            raise UnknownItemType(f"item {item.get('id')!r} has no whole number in "
                                  f"[{low:g}, {high:g}]")
        return rng.randint(first, last)
    # two decimals keep the stored text short; clamp in case rounding crossed an end
    return min(high, max(low, round(rng.uniform(low, high), 2)))


def random_ranking(robots: Sequence[Mapping[str, Any]], rng: random.Random) -> list[str]:
    """A random complete ranking (best first) of the ranking page's robots (its
    ``conditions``), by their opaque keys, as the browser sends it."""
    keys = [str(robot["key"]) for robot in robots]
    rng.shuffle(keys)
    return keys


def comprehension_answers(instrument: Mapping[str, Any], previous: Mapping[str, Any],
                          wrong: Collection[str], tried: dict[str, set[str]],
                          rng: random.Random) -> dict[str, Any]:
    """One try of a comprehension check whose right answers the bot is not told: the first
    try at random; after a wrong try the answers that were right again and, for each question
    in ``wrong``, an option not tried yet. ``previous`` is the last try's answers; ``tried``
    (question id -> values given so far) is updated."""
    answers: dict[str, Any] = {}
    for item in instrument["items"]:
        item_id = str(item["id"])
        seen = tried.setdefault(item_id, set())
        if item_id in previous and item_id not in wrong:
            answers[item_id] = previous[item_id]
        elif item["type"] == "single_choice":
            values = [str(option["value"]) for option in item["options"]]
            fresh = [value for value in values if value not in seen]
            answers[item_id] = rng.choice(fresh or values)
        else:  # not a check question (the server grades single choices only): any answer
            answers[item_id] = _answer(item, rng)
        seen.add(str(answers[item_id]))
    return answers
