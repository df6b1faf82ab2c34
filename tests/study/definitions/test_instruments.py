"""Questionnaire instruments: the shipped files, loading errors, answer and ranking validation."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import pytest

from backend.study.definitions import INSTRUMENTS_DIR
from backend.study.definitions.instruments import (
    Instrument,
    LikertItem,
    NumberItem,
    SemanticDifferentialItem,
    SingleChoiceItem,
    load_instruments,
    parse_instrument,
    ranking_keys,
    validate_answers,
    validate_ranking,
)
from backend.study.errors import AnswersInvalid, ConfigError


@pytest.fixture(scope="module")
def shipped() -> dict[str, Instrument]:
    return load_instruments(INSTRUMENTS_DIR)


# --- the shipped instruments -----------------------------------------------------------------
def test_shipped_instruments_have_the_papers_item_counts(shipped: dict[str, Instrument]) -> None:
    counts = {name: len(instrument.items) for name, instrument in shipped.items()}
    assert {k: counts[k] for k in ("trust", "likeability", "willingness", "nars")} == {
        "trust": 4, "likeability": 5, "willingness": 4, "nars": 14}
    assert set(shipped) == {"trust", "likeability", "willingness", "nars", "demographics",
                            "frozen_lake_comprehension"}


def test_post_round_scales_are_five_point(shipped: dict[str, Instrument]) -> None:
    for name, kind in (("trust", LikertItem), ("willingness", LikertItem),
                       ("likeability", SemanticDifferentialItem)):
        for item in shipped[name].items:
            assert isinstance(item, kind), (name, item.id)
            assert item.points == 5 and not item.reverse
    assert shipped["trust"].items[3].text == "Overall, I trust the robot."
    pairs = [(i.left, i.right) for i in shipped["likeability"].items
             if isinstance(i, SemanticDifferentialItem)]
    assert pairs == [("Dislike", "Like"), ("Unfriendly", "Friendly"), ("Unkind", "Kind"),
                     ("Unpleasant", "Pleasant"), ("Awful", "Nice")]


def test_nars_flags_the_published_reverse_keyed_items(shipped: dict[str, Instrument]) -> None:
    nars = shipped["nars"]
    reverse = {item.id: item.text for item in nars.items
               if isinstance(item, LikertItem) and item.reverse}
    assert reverse == {
        "nars_01": "I would feel relaxed talking with robots.",
        "nars_05": "If robots had emotions, I would be able to make friends with them.",
        "nars_06": "I feel comfortable being with robots that have emotions."}
    assert all(isinstance(i, LikertItem) and i.points == 5 for i in nars.items)


def test_demographics_items(shipped: dict[str, Instrument]) -> None:
    demo = shipped["demographics"]
    age = demo.item("age")
    assert isinstance(age, NumberItem) and (age.min, age.max, age.integer) == (18, 100, True)
    assert isinstance(demo.item("gender"), SingleChoiceItem)
    assert isinstance(demo.item("education"), SingleChoiceItem)
    assert demo.item("robot_experience").required
    with pytest.raises(KeyError):
        demo.item("shoe_size")


# --- loading errors --------------------------------------------------------------------------
GOOD_ITEM = "  - {id: q1, type: likert, text: Hi, points: 5, anchors: [Low, High]}\n"
HEAD = "id: probe\ntitle: Probe\nitems:\n"


def load_one(tmp_path: Path, body: str, name: str = "probe") -> Instrument:
    (tmp_path / f"{name}.yaml").write_text(body)
    return load_instruments(tmp_path)[name]


def config_error(tmp_path: Path, body: str, name: str = "probe") -> str:
    with pytest.raises(ConfigError) as info:
        load_one(tmp_path, body, name)
    return info.value.message


def test_a_valid_file_loads(tmp_path: Path) -> None:
    instrument = load_one(tmp_path, HEAD + GOOD_ITEM)
    assert instrument.item("q1").required


@pytest.mark.parametrize(("body", "where", "fix"), [
    (HEAD + GOOD_ITEM.replace("points: 5", "points: 5, colour: red"),
     "items.0.colour: unknown field", "remove `colour`"),
    (HEAD + "  - {id: q1, type: slider, text: Hi}\n",
     "items.0: unknown type 'slider'", "set `type:` to one of"),
    (HEAD + "  - {id: q1, text: Hi}\n", "items.0: the `type` field is missing", "add `type:`"),
    (HEAD + GOOD_ITEM + GOOD_ITEM, "items.1.id: item id 'q1' is already used by items.0",
     "give every item its own id"),
    (HEAD + GOOD_ITEM.replace("[Low, High]", "[Low, Mid, High]"),
     "items.0.anchors: 3 anchors for a 5-point scale", "exactly two end labels"),
    (HEAD + GOOD_ITEM.replace("points: 5", "points: 12"),
     "items.0.points: 12 is out of range", "at most 11"),
    (HEAD + "  - {id: q1, type: single_choice, text: Hi, reverse: true, options: "
            "[{value: a, label: A}, {value: b, label: B}]}\n",
     "items.0.reverse: unknown field", "only likert and semantic_differential"),
    (HEAD + "  - {id: q1, type: single_choice, text: Hi, options: "
            "[{value: a, label: A}, {value: a, label: B}]}\n",
     "items.0.options.1.value: value 'a' is already used by options.0", "its own value"),
    (HEAD + "  - {id: q1, type: number, text: Age, min: 100, max: 18}\n",
     "items.0.max: max 18 is below min 100", "swap"),
    (HEAD + "  - {id: Q-1, type: text, text: Hi}\n", "items.0.id: 'Q-1' has characters",
     "lower-case letters"),
    ("id: probe\ntitle: Probe\nitems: []\n", "items: needs at least 1 entry", "add entries"),
])
def test_loading_errors_name_file_field_and_fix(tmp_path: Path, body: str, where: str,
                                                fix: str) -> None:
    message = config_error(tmp_path, body)
    assert f"probe.yaml: {where}" in message
    assert "Fix: " in message and fix in message.split("Fix: ", 1)[1]


def test_id_must_match_the_file_name(tmp_path: Path) -> None:
    message = config_error(tmp_path, HEAD + GOOD_ITEM, name="other")
    assert "other.yaml: id: 'probe' differs from the file name 'other'" in message
    assert "Fix: rename the file to probe.yaml" in message


def test_yaml_errors_name_the_line(tmp_path: Path) -> None:
    message = config_error(tmp_path, HEAD + GOOD_ITEM + "  - {id: q2, text: [unclosed\n")
    assert "probe.yaml: line 6" in message and "YAML syntax error" in message


def test_problems_in_several_files_are_reported_together(tmp_path: Path) -> None:
    (tmp_path / "one.yaml").write_text("id: one\ntitle: One\nitems: []\n")
    (tmp_path / "two.yaml").write_text("id: two\ntitle: Two\nitemz: []\n")
    with pytest.raises(ConfigError) as info:
        load_instruments(tmp_path)
    assert "one.yaml: items:" in info.value.message
    assert "two.yaml: itemz: unknown field" in info.value.message
    assert len(info.value.detail["problems"]) >= 2


def test_missing_directory_is_a_config_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="not a directory"):
        load_instruments(tmp_path / "nope")


# --- answers ---------------------------------------------------------------------------------
PROBE = parse_instrument("""
id: probe
title: Probe
items:
  - {id: agree, type: likert, text: A, points: 5, anchors: [Low, High]}
  - {id: agree_rev, type: likert, text: B, points: 5, anchors: [Low, High], reverse: true}
  - {id: pair, type: semantic_differential, text: C, points: 7, left: Bad, right: Good,
     reverse: true}
  - {id: colour, type: single_choice, text: D,
     options: [{value: red, label: Red}, {value: "2", label: Two}]}
  - {id: age, type: number, text: E, min: 18, max: 100, integer: true}
  - {id: height, type: number, text: F, min: 0.5, max: 2.5, required: false}
  - {id: note, type: text, text: G, max_length: 10, required: false}
""", "probe.yaml")

GOOD: dict[str, Any] = {"agree": 2, "agree_rev": 2, "pair": "3", "colour": "red", "age": 30,
                        "height": "1.75", "note": "  fine  "}


def test_valid_answers_carry_raw_numeric_and_scored_values() -> None:
    valid = validate_answers(PROBE, GOOD)
    assert set(valid) == set(GOOD)
    assert (valid["agree"].raw, valid["agree"].numeric, valid["agree"].scored) == ("2", 2.0, 2.0)
    assert (valid["colour"].raw, valid["colour"].numeric, valid["colour"].scored) == (
        "red", None, None)
    assert (valid["age"].raw, valid["age"].numeric) == ("30", 30.0)
    assert (valid["height"].raw, valid["height"].numeric) == ("1.75", 1.75)
    assert valid["note"].raw == "fine"


def test_reverse_items_are_scored_points_plus_one_minus_the_answer() -> None:
    valid = validate_answers(PROBE, GOOD)
    assert valid["agree_rev"].numeric == 2.0 and valid["agree_rev"].scored == 4.0  # 5 + 1 - 2
    assert valid["pair"].numeric == 3.0 and valid["pair"].scored == 5.0  # 7 + 1 - 3
    extreme = validate_answers(PROBE, {**GOOD, "agree_rev": 5, "pair": 1})
    assert extreme["agree_rev"].scored == 1.0 and extreme["pair"].scored == 7.0


def test_every_bad_item_is_reported_at_once() -> None:
    answers = {"agree": 6, "agree_rev": 2.5, "colour": "blue", "age": 25.5, "height": "tall",
               "note": "x" * 11, "mood": 3}  # pair missing
    with pytest.raises(AnswersInvalid) as info:
        validate_answers(PROBE, answers)
    detail = info.value.detail
    assert set(detail) == {"agree", "agree_rev", "pair", "colour", "age", "height", "note",
                           "mood"}
    assert "between 1 and 5" in detail["agree"]
    assert "whole number" in detail["agree_rev"]
    assert detail["pair"] == "an answer is required"
    assert "not one of the options" in detail["colour"]
    assert "whole number" in detail["age"]
    assert "must be a number" in detail["height"]
    assert "at most 10" in detail["note"]
    assert "not an item" in detail["mood"]
    assert info.value.code == "answers_invalid"


@pytest.mark.parametrize(("item", "value", "fragment"), [
    ("age", 17, "between 18 and 100"),
    ("age", 101, "between 18 and 100"),
    ("age", True, "must be a number"),
    ("age", float("nan"), "finite"),
    ("agree", True, "whole number"),
    ("agree", 0, "between 1 and 5"),
    ("agree", "three", "whole number"),
    ("colour", 3, "not one of the options"),
    ("colour", ["red"], "not one of the options"),
    ("note", 5, "must be text"),
    ("agree", "   ", "required"),
    ("agree", None, "required"),
])
def test_single_bad_values(item: str, value: Any, fragment: str) -> None:
    with pytest.raises(AnswersInvalid) as info:
        validate_answers(PROBE, {**GOOD, item: value})
    assert list(info.value.detail) == [item]
    assert fragment in info.value.detail[item]


def test_optional_items_may_be_left_out_or_blank() -> None:
    answers = {k: v for k, v in GOOD.items() if k not in {"height", "note"}}
    assert "height" not in validate_answers(PROBE, answers)
    assert "note" not in validate_answers(PROBE, {**answers, "note": "   "})


def test_numbers_given_as_text_or_integral_floats_are_accepted() -> None:
    valid = validate_answers(PROBE, {**GOOD, "agree": "4", "age": 40.0, "colour": 2})
    assert valid["agree"].scored == 4.0
    assert valid["age"].raw == "40"
    assert valid["colour"].raw == "2"  # an int matches the option value "2"


# --- ranking ---------------------------------------------------------------------------------
CONDITIONS = ["heuristic", "bayes_pomcp", "adv_bayes_pomcp"]
KEYS = ranking_keys("a-participants-public-id", CONDITIONS)
KEY = {condition: key for key, condition in KEYS.items()}


def test_ranking_keys_are_opaque_and_the_participants_own() -> None:
    assert list(KEYS.values()) == CONDITIONS  # in the start order
    assert all(re.fullmatch(r"r[0-9a-f]{16}", key) for key in KEYS)
    assert ranking_keys("a-participants-public-id", CONDITIONS) == KEYS  # every worker agrees
    other = ranking_keys("another-public-id", CONDITIONS)
    assert not set(other) & set(KEYS)
    # a key stands for a start position, so it says nothing of the condition there
    assert list(ranking_keys("a-participants-public-id", CONDITIONS[::-1])) == list(KEYS)


def test_a_complete_ranking_is_returned_best_first_as_condition_ids() -> None:
    ranking = ["bayes_pomcp", "heuristic", "adv_bayes_pomcp"]
    assert validate_ranking([KEY[c] for c in ranking], KEYS) == ranking


@pytest.mark.parametrize(("ranking", "detail"), [
    (["bayes_pomcp", "bayes_pomcp", "heuristic"],
     {"bayes_pomcp": "ranked more than once", "adv_bayes_pomcp": "not ranked"}),
    (["bayes_pomcp", "heuristic"], {"adv_bayes_pomcp": "not ranked"}),
    ([], {c: "not ranked" for c in CONDITIONS}),
])
def test_incomplete_or_tied_rankings_are_refused_by_key(ranking: list[str],
                                                        detail: dict[str, str]) -> None:
    with pytest.raises(AnswersInvalid) as info:
        validate_ranking([KEY[c] for c in ranking], KEYS)
    assert set(info.value.detail) == {KEY[c] for c in detail}
    for condition, fragment in detail.items():
        assert fragment in info.value.detail[KEY[condition]]
    assert not set(CONDITIONS) & set(str(info.value).split())


def test_unknown_entries_and_condition_ids_are_refused_without_being_echoed() -> None:
    for guess in (CONDITIONS, [KEY["heuristic"], KEY["bayes_pomcp"], "adv_bayes_pomcp"],
                  [*KEYS, "pomcp"]):
        with pytest.raises(AnswersInvalid) as info:
            validate_ranking(guess, KEYS)
        detail = info.value.detail
        assert "not a robot on this page" in detail["ranking"]
        assert set(detail) <= {*KEYS, "ranking"}
        assert not any(c in f"{info.value} {detail}" for c in [*CONDITIONS, "pomcp"])


def test_a_ranking_must_be_a_list() -> None:
    with pytest.raises(AnswersInvalid) as info:
        validate_ranking(KEY["bayes_pomcp"], KEYS)
    assert "ranking" in info.value.detail
