"""The config keys of the participant's pages: the comprehension check, attention checks,
transitions, the debriefing page and the robots' colours; and where the plan puts them."""

from __future__ import annotations

import random
from typing import Any

import pytest

from backend.study.definitions import STUDY_CONFIG_DIR, load_study
from backend.study.definitions.checks import with_checks
from backend.study.definitions.instruments import Instrument, SingleChoiceItem
from backend.study.definitions.plan import build_plan
from backend.study.definitions.study import study_warnings
from tests.study.definitions.test_config import (
    INSTRUMENTS,
    parse,
    problems_of,
    the_problem,
    variant,
)


def _comprehension_without_answers() -> dict[str, Instrument]:
    broken = INSTRUMENTS["frozen_lake_comprehension"]
    first = broken.items[0]
    assert isinstance(first, SingleChoiceItem)
    items = (first.model_copy(update={"correct": None}), *broken.items[1:])
    return {**INSTRUMENTS, broken.id: broken.model_copy(update={"items": items})}


def test_a_comprehension_question_needs_its_right_answer() -> None:
    from backend.study.definitions import parse_study
    from tests.study.definitions.test_config import DEMO_TEXT, MAPS

    with pytest.raises(Exception) as info:
        parse_study(DEMO_TEXT, "demo.yaml", maps=MAPS,
                    instruments=_comprehension_without_answers())
    assert "item 'fall' of frozen_lake_comprehension has no correct answer" in str(info.value)
    optional = INSTRUMENTS["frozen_lake_comprehension"]
    items = (optional.items[0].model_copy(update={"required": False}), *optional.items[1:])
    with pytest.raises(Exception, match="item 'fall' of frozen_lake_comprehension is optional"):
        parse_study(DEMO_TEXT, "demo.yaml", maps=MAPS, instruments={
            **INSTRUMENTS, optional.id: optional.model_copy(update={"items": items})})
    unknown = the_problem(variant(lambda d: d["comprehension"].update(instrument="quiz")),
                          "comprehension.instrument")
    assert "unknown instrument 'quiz'" in unknown


def test_a_right_answer_must_be_an_option() -> None:
    with pytest.raises(ValueError, match="'maybe' is not an option value"):
        SingleChoiceItem.model_validate({"id": "q", "type": "single_choice", "text": "?",
                                         "options": [{"value": "a", "label": "A"},
                                                     {"value": "b", "label": "B"}],
                                         "correct": "maybe"})
    with pytest.raises(ValueError):  # a section the instructions page does not have
        SingleChoiceItem.model_validate({"id": "q", "type": "single_choice", "text": "?",
                                         "options": [{"value": "a", "label": "A"},
                                                     {"value": "b", "label": "B"}],
                                         "correct": "a", "instructions": "nowhere"})


@pytest.mark.parametrize(("change", "field", "words"), [
    (lambda d: d["attention_checks"]["items"][0].update(instrument="trust"),
     "attention_checks.items.0.instrument", "not a pre-study questionnaire"),
    (lambda d: d["attention_checks"]["items"][1].update(round=3),
     "attention_checks.items.1.round", "no trust questionnaire after main round 3"),
    (lambda d: d["attention_checks"]["items"][1].update(answer=6),
     "attention_checks.items.1.answer", "'6' is not an answer"),
    (lambda d: d["attention_checks"]["items"][0].update(like="age_group"),
     "attention_checks.items.0.like", "has no item 'age_group'"),
    (lambda d: d["attention_checks"]["items"][0].update(like="gender_self_description"),
     "attention_checks.items.0.like", "a text item cannot check an answer"),
    (lambda d: d["attention_checks"]["items"][1].update(id="attention_pre"),
     "attention_checks.items.1.id", "already used"),
    (lambda d: d["attention_checks"]["items"][1].update(position=9),
     "attention_checks.items.1.position", "trust has 4 items"),
])
def test_a_misplaced_attention_check_is_refused_with_a_fix(change: Any, field: str,
                                                           words: str) -> None:
    assert words in the_problem(variant(change), field)


def test_fewer_than_two_attention_checks_in_a_long_study_is_a_warning_not_an_error() -> None:
    shipped = parse(variant(lambda d: d))
    assert study_warnings(shipped) == []
    one = parse(variant(lambda d: d["attention_checks"]["items"].pop()))
    (warning,) = study_warnings(one)
    assert "1 check(s) in a study of 10 minutes" in warning and "at least two" in warning
    short = parse(variant(lambda d: (d["attention_checks"]["items"].clear(),
                                     d.update(estimated_minutes=4))))
    assert study_warnings(short) == []


def test_an_adversarial_robot_or_deception_needs_a_debriefing_page() -> None:
    def adversarial(d: dict[str, Any]) -> None:
        d.pop("debrief")
        d["conditions"][1]["policy"] = "adv_bayes_pomcp"

    assert "adversarial robot (bayes_pomcp)" in the_problem(variant(adversarial), "debrief")
    deceiving = variant(lambda d: (d.pop("debrief"), d.update(deception=True)))
    assert "deception: true but no debriefing page" in the_problem(deceiving, "debrief")
    assert parse(variant(lambda d: d.pop("debrief"))).debrief is None  # neither: optional
    assert problems_of(variant(lambda d: d.update(deception="yes")))  # strict boolean


def test_transition_texts_take_only_the_robot_placeholder_and_colours_are_hex() -> None:
    bad = variant(lambda d: d["transitions"]["new_robot"].update(text="Meet {robto}."))
    assert "are not supported" in the_problem(bad, "transitions.new_robot.text")
    colour = variant(lambda d: d["conditions"][0].update(colour="red"))
    assert problems_of(colour)
    assert parse(variant(lambda d: d["conditions"][0].update(colour="#0072b2"))) \
        .conditions[0].colour == "#0072b2"


def _plan(seed: int = 1) -> list[dict[str, Any]]:
    config = load_study(STUDY_CONFIG_DIR / "demo.yaml")
    return build_plan(config, ["interrupt_explain", "bayes_pomcp"], ["SMALL3", "SMALL4"],
                      random.Random(seed))


def test_the_plan_puts_checks_transitions_and_debrief_where_the_config_says() -> None:
    plan = _plan()
    kinds = [p["kind"] if p["kind"] != "transition" else f"transition:{p['name']}"
             for p in plan]
    assert kinds == [
        "consent", "questionnaire", "instructions", "comprehension",
        "transition:before_demo", "round", "transition:before_practice", "round",
        "transition:before_main", "round", "questionnaire",
        "transition:new_robot", "round", "questionnaire",
        "ranking", "debrief", "complete"]
    first_main = plan[8]
    assert first_main["title"] == "The main rounds" and first_main["robot"] == "interrupt_explain"
    assert first_main["paragraphs"][1] == ("The next rounds are played with Robot A. It may "
                                          "behave differently from the robots before.")
    second = plan[11]
    assert second["title"] == "You will now work with Robot B"
    assert [p.get("attention_checks") for p in plan if p["kind"] == "questionnaire"] == [
        ["attention_pre"], ["attention_round_1"], []]


def test_the_ranking_starts_in_an_order_of_the_participants_own() -> None:
    starts = {tuple(next(p for p in _plan(seed) if p["kind"] == "ranking")["conditions"])
              for seed in range(20)}
    assert starts == {("interrupt_explain", "bayes_pomcp"), ("bayes_pomcp", "interrupt_explain")}
    assert _plan(7) == _plan(7)  # seeded: the same participant gets the same plan


def test_attention_checks_go_where_placed_with_the_answer_format_of_their_model() -> None:
    config = load_study(STUDY_CONFIG_DIR / "demo.yaml")
    trust = INSTRUMENTS["trust"]
    shown = with_checks(trust, (config.attention_checks.items[1],))
    assert [i.id for i in shown.items] == ["predictable", "dependable", "attention_round_1",
                                          "faith_future", "overall"]
    check = shown.items[2]
    assert check.type == "likert" and check.text.startswith("This is an attention check")
    assert check.model_dump()["anchors"] == trust.items[0].model_dump()["anchors"]
