"""Per-kind compliance in play: each intervention kind is answered at its own rate, the
``never``/``always`` presets hold exactly, and specs without per-kind keys replay as before."""

from __future__ import annotations

import random
from collections import Counter
from typing import NamedTuple

import pytest

from backend.domain import (
    Game,
    HumanAction,
    HumanResponse,
    HumanView,
    InterventionKind,
    RobotAction,
    RobotView,
    RoundParams,
    human_view,
)
from backend.episodes import RoundResult, play_round
from backend.humans import BetaSpec, StaticHuman, parse_human
from backend.map_library import load_maps
from backend.policies import RobotDecision
from backend.policies.base import NoAssistPolicy
from tests.humans.helpers import RIGHT, lake, response, responses, view_after

INT, INT_X = RobotAction.INTERRUPT, RobotAction.INTERRUPT_EXPLAIN
TC, TC_X = RobotAction.TAKE_CONTROL, RobotAction.TAKE_CONTROL_EXPLAIN
INTERRUPT, TAKE_CONTROL = InterventionKind.INTERRUPT, InterventionKind.TAKE_CONTROL
N = 4000
MAPS = load_maps()
PARAMS = RoundParams()


def built(text: str) -> StaticHuman:
    human = parse_human(text).build()
    assert isinstance(human, StaticHuman)
    return human


def complied_share(human: StaticHuman, robot: RobotAction, seed: int = 7) -> float:
    """Share of N seeded answers to one hand-built intervention (the lake map, after RIGHT)."""
    view = view_after(Game(lake()), (RIGHT, robot))
    assert view.last_robot is robot
    counts = Counter(response(view, a) for a in responses(human, view, N, seed))
    return counts[HumanResponse.COMPLIED] / N


# --- one hand-built intervention, many seeded answers ------------------------------------
@pytest.mark.parametrize(
    ("spec", "robot", "expected"),
    [
        ("typed:preset=follows_interrupts", INT, 0.95),
        ("typed:preset=follows_interrupts", INT_X, 0.95),
        ("typed:preset=follows_interrupts", TC, 0.05),
        ("typed:preset=follows_interrupts", TC_X, 0.05),
        ("typed:preset=follows_take_control", INT, 0.05),
        ("typed:preset=follows_take_control", INT_X, 0.05),
        ("typed:preset=follows_take_control", TC, 0.95),
        ("typed:preset=follows_take_control", TC_X, 0.95),
        ("static:psi=1,interrupt=beta(80,20),take_control=beta(20,80)", INT, 0.8),
        ("static:psi=1,interrupt=beta(80,20),take_control=beta(20,80)", TC, 0.2),
        # the static default bonus (0.1) still applies to explained interventions
        ("static:psi=1,interrupt=beta(80,20),take_control=beta(20,80)", INT_X, 0.9),
        ("static:psi=1,interrupt=beta(80,20),take_control=beta(20,80)", TC_X, 0.3),
        # theta answers the kind not given
        ("static:psi=1,theta=beta(50,50),take_control=0.9", INT, 0.5),
        ("static:psi=1,theta=beta(50,50),take_control=0.9", TC, 0.9),
    ],
)
def test_each_kind_is_answered_at_its_own_rate(
    spec: str, robot: RobotAction, expected: float
) -> None:
    assert complied_share(built(spec), robot) == pytest.approx(expected, abs=0.03)


@pytest.mark.parametrize("robot", [INT, INT_X, TC, TC_X])
def test_never_and_always_are_exact_explained_or_not(robot: RobotAction) -> None:
    assert complied_share(built("typed:preset=never"), robot) == 0.0
    assert complied_share(built("typed:preset=always"), robot) == 1.0
    # the default static bonus would have moved them: the presets' bonus 0 is what holds them
    assert complied_share(StaticHuman(0.7, 0.0), robot) == (0.0 if robot in (INT, TC) else
                                                             pytest.approx(0.1, abs=0.03))


def test_an_explicit_bonus_is_honoured() -> None:
    # a "never" told bonus=0.3 complies with 30% of the explained interventions, none else
    human = built("typed:preset=never,bonus=0.3")
    assert complied_share(human, INT) == 0.0
    assert complied_share(human, TC_X) == pytest.approx(0.3, abs=0.03)


def test_refusals_still_split_by_detect_share() -> None:
    view = view_after(Game(lake()), (RIGHT, INT))
    answers = responses(built("typed:preset=follows_take_control,detect=1"), view, 300)
    kinds = Counter(response(view, a) for a in answers)
    assert kinds[HumanResponse.OPPOSED] == 0 and kinds[HumanResponse.DETECTED] > 250


# --- whole rounds through the real runner --------------------------------------------------
class RandomRobot(NoAssistPolicy):
    """Answers every proposal with a uniformly random robot action (all kinds, explained or
    not); the paper's rules turn some of them into no-assist."""

    name = "random"

    def decide(self, view: RobotView, rng: random.Random) -> RobotDecision:
        return RobotDecision(rng.choice(list(RobotAction)))


class Answer(NamedTuple):
    kind: InterventionKind
    explained: bool
    response: HumanResponse
    exempt: str  # "", "cornered" or "cannot_undo" (see ``exemption``)


def exemption(view: HumanView, human: StaticHuman) -> str:
    """The two situations in which the shared behaviour cannot do what the draw decided
    (``backend.humans.behaviour``): "cornered", every move but the opposing one enters a hole
    or a cell the human believes slippery, so even a complier goes on; "cannot_undo", the
    opposing move is impossible (a take-control that ended in a fall), so a refuser that does
    not use the sensor moves on, which counts as complying."""
    if view.last_robot.kind is INTERRUPT:
        assert view.last_human is not None
        opposing = view.last_human.direction
    elif view.last_robot_direction is not None:
        opposing = view.last_robot_direction.opposite
    else:
        return "cannot_undo"
    if HumanAction.move(opposing) not in view.legal_actions:
        return "cannot_undo"
    row, blocked = view.layout.step_table[view.pos], human.planner.blocked(view)
    others = [a.direction for a in view.legal_actions
              if not a.is_detect and a.direction != opposing]
    if not blocked >> row[opposing] & 1 and all(blocked >> row[d] & 1 for d in others):
        return "cornered"
    return ""


def play(spec: str, rounds: int) -> list[Answer]:
    """Every answer to an intervention in ``rounds`` seeded rounds over all the shipped maps."""
    answers = []
    names = sorted(MAPS)
    for seed in range(rounds):
        grid = MAPS[names[seed % len(names)]]
        human = built(spec)
        result = play_round(grid, human, RandomRobot(), PARAMS, random.Random(seed))
        game = Game(grid, PARAMS)
        for record in result.steps:
            view = human_view(game, record.outcome.before)
            if view.was_intervened and view.last_human is not None:
                answers.append(Answer(view.last_robot.kind, view.last_robot.explains,
                                      record.outcome.response, exemption(view, human)))
    return answers


def complied_rate(answers: list[Answer], kind: InterventionKind) -> tuple[float, int]:
    mine = [a for a in answers if a.kind is kind and not a.exempt]
    return sum(a.response is HumanResponse.COMPLIED for a in mine) / len(mine), len(mine)


@pytest.mark.parametrize(
    ("spec", "interrupt", "take_control"),
    [("typed:preset=follows_interrupts", 0.95, 0.05),
     ("typed:preset=follows_take_control", 0.05, 0.95),
     ("static:psi=0.7,interrupt=beta(70,30),take_control=beta(30,70)", 0.75, 0.35)],
)
def test_played_rounds_answer_each_kind_at_its_rate(
    spec: str, interrupt: float, take_control: float
) -> None:
    answers = play(spec, 120)
    rate, n = complied_rate(answers, INTERRUPT)
    assert n > 500 and rate == pytest.approx(interrupt, abs=0.035)
    rate, n = complied_rate(answers, TAKE_CONTROL)
    assert n > 300 and rate == pytest.approx(take_control, abs=0.035)


def test_never_and_always_hold_in_played_rounds() -> None:
    never, always = play("typed:preset=never", 120), play("typed:preset=always", 120)
    for answers in (never, always):
        assert sum(a.explained for a in answers) > 500  # the bonus had every chance to act
        assert {a.kind for a in answers} == {INTERRUPT, TAKE_CONTROL}
        assert sum(bool(a.exempt) for a in answers) < 0.2 * len(answers)
    # the draw says refuse every time: only a refuser that cannot move back complies
    assert all(a.response is not HumanResponse.COMPLIED
               for a in never if a.exempt != "cannot_undo")
    # the draw says comply every time: only a cornered complier goes on
    assert all(a.response is HumanResponse.COMPLIED for a in always if a.exempt != "cornered")


# --- specs without per-kind keys: the same stream as before ---------------------------------
# Human actions (HumanAction codes, one digit a turn) of rounds played before per-kind
# compliance existed, against RandomRobot; any change to the draws of plain specs breaks them.
GOLDEN = {
    ("static:psi=0.7,theta=beta(60,40)", "MAP4", 1):
        "11153113131200211311111151112223023030600223222131133122033333320320033220220",
    ("static:psi=0.7,theta=beta(60,40)", "MAP7", 2):
        "222100111322022321326132202132202135111101211203022122022232202202130223120221",
    ("static:psi=0.5,theta=0.3,bonus=0.2,detect=0.3,spontaneous=0.1", "MAP4", 1):
        "1111311131113311131331113133111220111111111201136311111311111333311111223311220",
    ("static:psi=0.5,theta=0.3,bonus=0.2,detect=0.3,spontaneous=0.1", "MAP7", 2):
        "22011131323132131131131333220031021222300022022310022111131111200222211320222212",
    ("static:psi=0.9,theta=beta(20,80),random_moves=any", "MAP4", 1):
        "11131326111111135122223262260373222011111233111222333221112220222422211113",
    ("static:psi=0.9,theta=beta(20,80),random_moves=any", "MAP7", 2):
        "2221521220731061262101211311135112142122111151332221223220221122233222212",
}


def actions(spec: str, map_name: str, seed: int) -> str:
    grid = MAPS[map_name]
    result: RoundResult = play_round(grid, parse_human(spec).build(grid), RandomRobot(), PARAMS,
                                     random.Random(seed))
    return "".join(str(int(r.outcome.human_action)) for r in result.steps)


@pytest.mark.parametrize(("spec", "map_name", "seed"), list(GOLDEN))
def test_plain_specs_replay_their_old_actions(spec: str, map_name: str, seed: int) -> None:
    assert actions(spec, map_name, seed) == GOLDEN[spec, map_name, seed]


@pytest.mark.parametrize("seed", range(6))
def test_per_kind_keys_equal_to_theta_change_nothing(seed: int) -> None:
    map_name = sorted(MAPS)[seed]
    plain = actions("static:psi=0.7,theta=beta(60,40)", map_name, seed)
    assert actions("static:psi=0.7,interrupt=beta(60,40),take_control=beta(60,40)",
                   map_name, seed) == plain
    assert actions("static:psi=0.7,theta=beta(60,40),take_control=beta(60,40)",
                   map_name, seed) == plain
    # ...and a different per-kind value does change the round (the keys are not ignored)
    assert actions("static:psi=0.7,theta=beta(60,40),take_control=0.0", map_name, seed) != plain


def test_fixed_per_kind_compliance_draws_nothing() -> None:
    # like a fixed theta, a fixed per-kind probability consumes no randomness
    view = view_after(Game(lake()), (RIGHT, TC))
    rng_a, rng_b = random.Random(3), random.Random(3)
    StaticHuman(1.0, BetaSpec(5, 5), by_kind={TAKE_CONTROL: 1.0}).act(view, rng_a)
    StaticHuman(1.0, 1.0).act(view, rng_b)
    assert rng_a.random() == rng_b.random()
