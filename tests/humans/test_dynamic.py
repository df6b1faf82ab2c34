"""Dynamic users: compliance counts that move with what the human observes."""

from __future__ import annotations

import itertools
import random
from collections import Counter

import pytest

from backend.domain import Game, HumanResponse, RobotAction, human_view, mask_of
from backend.humans import BetaSpec, DynamicHuman, DynamicRules, HumanModel
from tests.humans.helpers import DOWN, RIGHT, lake, response, responses, view_after

NA, INT, INT_X = RobotAction.NO_ASSIST, RobotAction.INTERRUPT, RobotAction.INTERRUPT_EXPLAIN
TC, TC_X = RobotAction.TAKE_CONTROL, RobotAction.TAKE_CONTROL_EXPLAIN
START = BetaSpec(60, 40)


def dyn(rules: DynamicRules, initial: BetaSpec = START) -> DynamicHuman:
    return DynamicHuman(0.7, initial, rules)


def test_is_a_human_model() -> None:
    assert isinstance(dyn(DynamicRules()), HumanModel)


def test_take_controls_lower_compliance_for_users_who_dislike_them() -> None:
    human = dyn(DynamicRules.dislikes_take_control())
    view = view_after(Game(lake()), (RIGHT, TC))
    rng = random.Random(0)
    means = [human.compliance_mean]
    for _ in range(12):
        human.act(view, rng)
        means.append(human.compliance_mean)
    assert means[1] == pytest.approx(55 / 100)  # one step of 5 counts
    assert all(b <= a for a, b in itertools.pairwise(means))
    assert human.counts == BetaSpec(10, 90)  # clamped at the original's bounds
    # interruptions leave this user's compliance alone
    other = dyn(DynamicRules.dislikes_take_control())
    other.act(view_after(Game(lake()), (RIGHT, INT)), rng)
    assert other.compliance_mean == pytest.approx(START.mean)


def test_fewer_compliant_answers_after_many_take_controls() -> None:
    view = view_after(Game(lake()), (RIGHT, TC))
    human = dyn(DynamicRules.dislikes_take_control(), BetaSpec(90, 10))
    answers = [response(view, a) for a in responses(human, view, 400)]
    early = sum(r is HumanResponse.COMPLIED for r in answers[:5])
    late = sum(r is HumanResponse.COMPLIED for r in answers[-200:]) / 200
    assert early >= 4 and late == pytest.approx(0.1, abs=0.06)


@pytest.mark.parametrize("robot", [INT_X, TC_X])
def test_explanations_raise_compliance_for_users_who_like_them(robot: RobotAction) -> None:
    human = dyn(DynamicRules.likes_explanations())
    view = view_after(Game(lake()), (RIGHT, robot))
    human.act(view, random.Random(0))
    assert human.compliance_mean == pytest.approx(65 / 100)
    for _ in range(20):
        human.act(view, random.Random(0))
    assert human.counts == BetaSpec(90, 10)
    plain = dyn(DynamicRules.likes_explanations())
    plain.act(view_after(Game(lake()), (RIGHT, INT)), random.Random(0))
    assert plain.compliance_mean == pytest.approx(START.mean)


def test_falls_lower_compliance_for_outcome_driven_users() -> None:
    g = Game(lake(human_errors=mask_of([1])))
    view = view_after(g, (RIGHT, NA))
    assert view.last_fell
    human = dyn(DynamicRules.outcome_driven())
    human.act(view, random.Random(0))
    assert human.counts == BetaSpec(55, 45)


def test_safe_take_controls_raise_compliance_for_outcome_driven_users() -> None:
    view = view_after(Game(lake()), (RIGHT, TC))
    assert not view.last_fell
    human = dyn(DynamicRules.outcome_driven())
    human.act(view, random.Random(0))
    assert human.counts == BetaSpec(61, 39)  # a fifth of a step: gradual


def test_a_followed_intervention_that_went_well_is_a_success() -> None:
    g = Game(lake())
    s, _ = g.step(g.initial_state(), int(RIGHT), int(INT))
    human = dyn(DynamicRules.outcome_driven(), BetaSpec(50, 50))
    rng = random.Random(0)
    while True:  # find a seeded draw where the human complies
        action = human.act(human_view(g, s), rng)
        if response(human_view(g, s), action) is HumanResponse.COMPLIED:
            break
        human.reset()
    assert action is DOWN and human.counts == BetaSpec(50, 50)
    s2, _ = g.step(s, int(action), int(NA))
    human.act(human_view(g, s2), rng)
    assert human.counts == BetaSpec(51, 49)
    # a plain free move that was not a response earns nothing
    s3, _ = g.step(s2, int(RIGHT), int(NA))
    human.act(human_view(g, s3), rng)
    assert human.counts == BetaSpec(51, 49)


def test_random_reset_draws_compliance_uniformly() -> None:
    view = view_after(Game(lake()), (RIGHT, INT))
    rules = DynamicRules(random_reset_prob=1.0)
    human = dyn(rules, BetaSpec(90, 10))
    counts = Counter(response(view, a) for a in responses(human, view, 4000))
    assert counts[HumanResponse.COMPLIED] / 4000 == pytest.approx(0.5, abs=0.03)


def test_explanation_bonus_defaults_to_the_original_dynamic_value() -> None:
    view = view_after(Game(lake()), (RIGHT, INT_X))
    human = dyn(DynamicRules(), BetaSpec(50, 50))
    counts = Counter(response(view, a) for a in responses(human, view, 4000))
    assert counts[HumanResponse.COMPLIED] / 4000 == pytest.approx(0.7, abs=0.03)


def test_reset_restores_the_initial_counts() -> None:
    human = dyn(DynamicRules.dislikes_take_control())
    human.act(view_after(Game(lake()), (RIGHT, TC)), random.Random(0))
    assert human.compliance_mean < START.mean
    human.reset()
    assert human.counts == START


def test_first_turn_observes_nothing() -> None:
    human = dyn(DynamicRules(take_control_penalty=1, explanation_gain=1, success_gain=1,
                             fall_penalty=1))
    human.act(view_after(Game(lake())), random.Random(0))
    assert human.counts == START


def test_describe_lists_rules_and_counts() -> None:
    info = dyn(DynamicRules.likes_explanations()).describe()
    assert info["model"] == "dynamic" and info["psi"] == 0.7
    rules = info["rules"]
    assert isinstance(rules, dict) and rules["explanation_gain"] == 1.0
    assert info["counts"] == [60.0, 40.0]


@pytest.mark.parametrize(
    "kwargs",
    [{"step": 0.0}, {"min_count": 0.0}, {"min_count": 50.0, "max_count": 40.0},
     {"random_reset_prob": 1.5}, {"fall_penalty": float("nan")}],
)
def test_invalid_rules_are_rejected(kwargs: dict[str, float]) -> None:
    with pytest.raises(ValueError):
        DynamicRules(**kwargs)  # type: ignore[arg-type]


def test_unknown_preset_lists_the_known_ones() -> None:
    with pytest.raises(ValueError, match="likes_explanations"):
        DynamicRules.preset("grumpy")
    assert DynamicRules.preset("Outcome") == DynamicRules.outcome_driven()
