"""The text specification of simulated-human populations."""

from __future__ import annotations

import random

import pytest

from backend.domain import Game, mask_of
from backend.humans import (
    BetaSpec,
    DynamicHuman,
    DynamicRules,
    HumanModel,
    StaticHuman,
    parse_human,
    parse_population,
)
from tests.humans.helpers import DOWN, lake, view_after


def test_static_beta_spec() -> None:
    factory = parse_human("static:psi=0.7,theta=beta(60,40)")
    human = factory.build()
    assert isinstance(human, StaticHuman) and isinstance(human, HumanModel)
    assert human.psi == 0.7 and human.compliance == BetaSpec(60, 40)
    assert human.explanation_bonus == 0.1 and human.detect_share == 0.5
    assert str(factory) == "static:psi=0.7,theta=beta(60,40)"


def test_static_fixed_theta_and_options() -> None:
    human = parse_human(" Static : PSI = 1, theta=0.25, bonus=0.2, detect=0.3, "
                        "spontaneous=0.1 ").build()
    assert isinstance(human, StaticHuman)
    assert human.compliance == 0.25 and human.explanation_bonus == 0.2
    assert human.detect_share == 0.3 and human.spontaneous_detect == 0.1


def test_dynamic_spec_with_defaults() -> None:
    human = parse_human("dynamic:psi=0.7,rule=explanations").build()
    assert isinstance(human, DynamicHuman)
    assert human.rules == DynamicRules.likes_explanations()
    assert human.initial == BetaSpec(50, 50) and human.explanation_bonus == 0.2
    assert parse_human("dynamic:rule=outcome_driven").psi == 0.7


def test_dynamic_combined_rules_and_overrides() -> None:
    factory = parse_human("dynamic:rule=take_control+explanations,theta=beta(70,30),"
                          "step=2,min=5,max=95,reset=0.4,fall_penalty=0.5")
    rules = factory.rules
    assert rules is not None
    assert rules.take_control_penalty == 1.0 and rules.explanation_gain == 1.0
    assert rules.fall_penalty == 0.5 and rules.step == 2.0
    assert (rules.min_count, rules.max_count, rules.random_reset_prob) == (5.0, 95.0, 0.4)
    assert rules.name == "dislikes_take_control+likes_explanations"


def test_each_build_is_a_fresh_model() -> None:
    factory = parse_human("dynamic:rule=take_control")
    a, b = factory(), factory()
    assert a is not b


def test_population_of_several_specs() -> None:
    specs = parse_population("static:psi=0.7,theta=beta(20,80); static:psi=0.7,theta=beta(80,20);"
                             "dynamic:psi=0.7,rule=outcome;")
    assert [f.kind for f in specs] == ["static", "static", "dynamic"]
    assert specs[1].compliance == BetaSpec(80, 20)


def test_oracle_spec_needs_the_true_map() -> None:
    grid = lake(human_errors=mask_of([1]))
    factory = parse_human("static:psi=1,theta=0.5,oracle=true")
    with pytest.raises(ValueError, match="true map"):
        factory.build()
    human = factory.build(grid)
    assert human.act(view_after(Game(grid)), random.Random(0)) is DOWN
    assert parse_human("static:psi=1,theta=0.5,oracle=no").build(grid).describe()[
        "oracle_map"] is None


def test_random_moves_option() -> None:
    default = parse_human("static:psi=0.7,theta=beta(60,40)")
    assert default.random_moves == "safe" and default.build().describe()["random_moves"] == "safe"
    literal = parse_human("static:psi=0.7,theta=beta(60,40),random_moves=any")
    human = literal.build()
    assert isinstance(human, StaticHuman) and human.random_moves == "any"
    assert human.describe()["random_moves"] == "any"
    assert str(literal) == "static:psi=0.7,theta=beta(60,40),random_moves=any"
    dynamic = parse_human("dynamic:rule=outcome, Random_Moves = SAFE").build()
    assert isinstance(dynamic, DynamicHuman) and dynamic.random_moves == "safe"
    assert parse_human("dynamic:rule=outcome,random_moves=any").build().describe()[
        "random_moves"] == "any"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "empty population"),
        (" ; ", "empty population"),
        ("robot:psi=1", "'static', 'typed' or 'dynamic'"),
        ("static", "expected 'static:key=value"),
        ("static:psi=0.7", "needs theta"),
        ("static:theta=0.5", "needs psi"),
        ("static:psi=abc,theta=0.5", "psi must be a number"),
        ("static:psi=1.5,theta=0.5", r"psi must be in \[0, 1\]"),
        ("static:psi=0.5,theta=1.5", r"theta must be in \[0, 1\]"),
        ("static:psi=0.5,theta=beta(0,4)", "must be a finite number > 0"),
        ("static:psi=0.5,theta=beta(x,4)", "beta parameters must be numbers"),
        ("static:psi=0.5,theta=gamma(1,2)", "beta\\(a,b\\) or a probability"),
        ("static:psi=0.5,theta=beta(1,2", "unbalanced"),
        ("static:psi=0.5,theta=beta1,2)", "unbalanced"),
        ("static:psi=0.5,theta=0.5,colour=red", "unknown key"),
        ("static:psi=0.5,theta=0.5,rule=outcome", "unknown key"),
        ("static:psi=0.5,psi=0.6,theta=0.5", "given twice"),
        ("static:psi=0.5,theta", "expected key=value"),
        ("static:psi=0.5,theta=0.5,detect=2", r"detect must be in \[0, 1\]"),
        ("static:psi=0.5,theta=0.5,bonus=5", r"bonus must be in \[-1, 1\]"),
        ("static:psi=0.5,theta=0.5,oracle=maybe", "oracle must be true or false"),
        ("static:psi=0.5,theta=0.5,random_moves=sometimes",
         "random_moves must be safe or any, got 'sometimes'"),
        ("dynamic:rule=outcome,random_moves=", "expected key=value"),
        ("dynamic:rule=outcome,random_moves=true", "random_moves must be safe or any"),
        ("dynamic:psi=0.7", "needs rule"),
        ("dynamic:rule=grumpy", "unknown dynamic rule 'grumpy'"),
        ("dynamic:rule=outcome+", "empty rule name"),
        ("dynamic:rule=outcome,theta=0.6", "must be beta\\(a,b\\) for a dynamic human"),
        ("dynamic:rule=outcome,step=0", "step must be > 0"),
    ],
)
def test_bad_specs_explain_the_problem(text: str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        parse_population(text)
