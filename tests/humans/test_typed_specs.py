"""Per-kind compliance in text specs: ``static:`` with interrupt=/take_control=, and ``typed:``."""

from __future__ import annotations

import pytest

from backend.domain import InterventionKind
from backend.humans import TYPED_PRESETS, BetaSpec, StaticHuman, parse_human, parse_population

INTERRUPT, TAKE_CONTROL = InterventionKind.INTERRUPT, InterventionKind.TAKE_CONTROL


def built(text: str) -> StaticHuman:
    human = parse_human(text).build()
    assert isinstance(human, StaticHuman)
    return human


@pytest.mark.parametrize(
    ("name", "interrupt", "take_control"),
    [("follows_interrupts", 0.95, 0.05), ("follows_take_control", 0.05, 0.95),
     ("never", 0.0, 0.0), ("always", 1.0, 1.0)],
)
def test_typed_presets_have_their_documented_values(
    name: str, interrupt: float, take_control: float
) -> None:
    assert TYPED_PRESETS[name] == (interrupt, take_control)
    factory = parse_human(f"typed:preset={name}")
    assert factory.kind == "typed" and factory.preset == name
    assert factory.psi == 0.7 and factory.explanation_bonus == 0.0
    assert factory.by_kind == {INTERRUPT: interrupt, TAKE_CONTROL: take_control}
    # the single-number summary for code that wants one: the mean of the two kinds
    assert factory.compliance == pytest.approx((interrupt + take_control) / 2)
    human = built(f"typed:preset={name}")
    assert human.compliance is None and human.explanation_bonus == 0.0
    assert human.compliance_for(INTERRUPT) == interrupt
    assert human.compliance_for(TAKE_CONTROL) == take_control


def test_typed_keys_override_the_preset() -> None:
    human = built(" Typed : Preset = Follows_Interrupts, psi=0.9, bonus=0.2, detect=0.3, "
                  "spontaneous=0.1, random_moves=any, take_control=beta(20,80) ")
    assert human.psi == 0.9 and human.explanation_bonus == 0.2
    assert human.detect_share == 0.3 and human.spontaneous_detect == 0.1
    assert human.random_moves == "any"
    assert human.compliance_for(INTERRUPT) == 0.95
    assert human.compliance_for(TAKE_CONTROL) == BetaSpec(20, 80)
    assert built("typed:preset=never,interrupt=0.4").compliance_for(INTERRUPT) == 0.4


def test_static_per_kind_key_overrides_theta_for_that_kind_only() -> None:
    factory = parse_human("static:psi=0.7,theta=beta(60,40),take_control=0.1")
    assert factory.kind == "static" and factory.preset is None
    assert factory.compliance == BetaSpec(60, 40)
    human = built("static:psi=0.7,theta=beta(60,40),take_control=0.1")
    assert human.compliance == BetaSpec(60, 40) and human.explanation_bonus == 0.1
    assert human.compliance_for(INTERRUPT) == BetaSpec(60, 40)
    assert human.compliance_for(TAKE_CONTROL) == 0.1
    other = built("static:psi=0.7,theta=0.5,interrupt=beta(90,10)")
    assert other.compliance_for(INTERRUPT) == BetaSpec(90, 10)
    assert other.compliance_for(TAKE_CONTROL) == 0.5


def test_static_with_both_kinds_needs_no_theta() -> None:
    factory = parse_human("static:psi=0.7,interrupt=beta(90,10),take_control=beta(10,90)")
    assert factory.compliance == pytest.approx(0.5)
    human = built("static:psi=0.7,interrupt=beta(90,10),take_control=beta(10,90)")
    assert human.compliance is None
    assert human.compliance_for(INTERRUPT) == BetaSpec(90, 10)
    assert human.compliance_for(TAKE_CONTROL) == BetaSpec(10, 90)


def test_plain_static_specs_have_no_per_kind_compliance() -> None:
    factory = parse_human("static:psi=0.7,theta=beta(60,40)")
    assert factory.by_kind == {} and factory.interrupt is None and factory.take_control is None
    human = built("static:psi=0.7,theta=beta(60,40)")
    assert human.by_kind == {}
    assert human.compliance_for(INTERRUPT) == human.compliance_for(TAKE_CONTROL) == BetaSpec(60,
                                                                                            40)
    # the log record of an old spec keeps exactly its old keys
    assert list(human.describe()) == ["model", "psi", "detect_share", "spontaneous_detect",
                                      "oracle_map", "random_moves", "compliance",
                                      "explanation_bonus"]


def test_describe_reports_the_compliance_of_each_kind() -> None:
    info = built("typed:preset=follows_interrupts").describe()
    assert info["model"] == "static" and info["compliance"] is None
    assert info["explanation_bonus"] == 0.0
    assert info["compliance_by_kind"] == {"interrupt": {"fixed": 0.95, "mean": 0.95},
                                          "take_control": {"fixed": 0.05, "mean": 0.05}}
    partial = built("static:psi=0.7,theta=beta(60,40),take_control=0.1").describe()
    assert partial["compliance"] == {"beta": [60.0, 40.0], "mean": 0.6}
    assert partial["compliance_by_kind"] == {
        "interrupt": {"beta": [60.0, 40.0], "mean": 0.6},
        "take_control": {"fixed": 0.1, "mean": 0.1}}


@pytest.mark.parametrize(
    "text",
    ["typed:preset=follows_interrupts", "typed:preset=never,psi=0.9,bonus=0.1",
     "typed:preset=always,take_control=beta(3,1),random_moves=any",
     "static:psi=0.7,theta=beta(60,40),interrupt=0.8",
     "static:psi=0.5,interrupt=0.9,take_control=beta(10,90),detect=0.2"],
)
def test_labels_round_trip(text: str) -> None:
    factory = parse_human(text)
    assert str(factory) == factory.label == text
    again = parse_human(str(factory))
    assert again == factory
    assert again.build().describe() == factory.build().describe()


def test_labels_drop_whitespace_and_still_round_trip() -> None:
    factory = parse_human(" typed: preset = never , psi = 0.9 ")
    assert str(factory) == "typed:preset=never,psi=0.9"
    assert parse_human(str(factory)) == factory


def test_from_preset_builds_what_the_spec_builds() -> None:
    for name in TYPED_PRESETS:
        direct = StaticHuman.from_preset(name)
        assert direct.describe() == built(f"typed:preset={name}").describe()
    assert StaticHuman.from_preset("never", 0.9, explanation_bonus=0.2).describe() == built(
        "typed:preset=never,psi=0.9,bonus=0.2").describe()


def test_population_mixes_typed_static_and_dynamic() -> None:
    specs = parse_population("typed:preset=never; static:psi=0.7,theta=beta(60,40),"
                             "interrupt=0.9; typed:preset=always,psi=1; dynamic:rule=outcome")
    assert [f.kind for f in specs] == ["typed", "static", "typed", "dynamic"]
    assert [f.preset for f in specs] == ["never", None, "always", None]
    assert specs[2].psi == 1.0


def test_constructor_checks_the_per_kind_mapping() -> None:
    with pytest.raises(ValueError, match="only when by_kind gives both"):
        StaticHuman(0.7, None)
    with pytest.raises(ValueError, match="only when by_kind gives both"):
        StaticHuman(0.7, None, by_kind={INTERRUPT: 0.5})
    with pytest.raises(ValueError, match="by_kind keys must be"):
        StaticHuman(0.7, 0.5, by_kind={InterventionKind.NONE: 0.5})
    with pytest.raises(ValueError, match=r"compliance must be in \[0, 1\]"):
        StaticHuman(0.7, 0.5, by_kind={TAKE_CONTROL: 1.5})
    with pytest.raises(ValueError, match="unknown typed preset 'grumpy'"):
        StaticHuman.from_preset("grumpy")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("robot:psi=1", "'static', 'typed' or 'dynamic'"),
        ("typed", "expected 'typed:key=value"),
        ("typed:psi=0.7", "a typed human needs preset="),
        ("typed:preset=grumpy", "unknown typed preset 'grumpy'; known: always, "
                                "follows_interrupts, follows_take_control, never"),
        ("typed:preset=", "expected key=value"),
        ("typed:preset=never,theta=0.5", "per kind: use interrupt=... and take_control=..."),
        ("typed:preset=never,rule=outcome", "unknown key.*for a typed human"),
        ("typed:preset=never,preset=always", "given twice"),
        ("typed:preset=never,psi=2", r"psi must be in \[0, 1\]"),
        ("typed:preset=never,psi=high", "psi must be a number"),
        ("typed:preset=never,bonus=2", r"bonus must be in \[-1, 1\]"),
        ("typed:preset=never,detect=-1", r"detect must be in \[0, 1\]"),
        ("typed:preset=never,interrupt=1.5", r"interrupt must be in \[0, 1\]"),
        ("typed:preset=never,interrupt=nan", r"interrupt must be in \[0, 1\]"),
        ("typed:preset=never,take_control=abc",
         r"take_control must be beta\(a,b\) or a probability, got 'abc'"),
        ("typed:preset=never,take_control=beta(0,1)",
         "take_control: beta parameter a must be a finite number > 0"),
        ("typed:preset=never,interrupt=beta(x,1)", "interrupt: beta parameters must be numbers"),
        ("typed:preset=never,interrupt=beta(1,2", "unbalanced"),
        ("static:psi=0.7,interrupt=0.9", r"needs theta=\.\.\. \(or both interrupt"),
        ("static:psi=0.7,take_control=0.9", "needs theta"),
        ("static:interrupt=0.9,take_control=0.1", "needs psi"),
        ("static:psi=0.7,theta=0.5,interrupt=0.9,take_control=0.1", "theta is unused"),
        ("static:psi=0.7,theta=0.5,preset=never", "unknown key"),
        ("static:psi=0.7,theta=0.5,interrupt=2", r"interrupt must be in \[0, 1\]"),
        ("dynamic:rule=outcome,interrupt=0.5", "unknown key"),
    ],
)
def test_bad_specs_explain_the_problem(text: str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        parse_population(text)
