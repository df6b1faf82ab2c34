"""Compliance: how a static human answers the robot's interventions."""

from __future__ import annotations

import random
from collections import Counter

import pytest

from backend.domain import (
    Direction,
    Game,
    HumanAction,
    HumanResponse,
    RobotAction,
    RoundParams,
    mask_of,
)
from backend.humans import BetaSpec, StaticHuman
from tests.humans.helpers import DOWN, LEFT, RIGHT, UP, lake, response, responses, view_after

INT, INT_X = RobotAction.INTERRUPT, RobotAction.INTERRUPT_EXPLAIN
TC, TC_X = RobotAction.TAKE_CONTROL, RobotAction.TAKE_CONTROL_EXPLAIN
N = 4000


def shares(model: StaticHuman, robot: RobotAction, seed: int = 7) -> Counter[HumanResponse]:
    view = view_after(Game(lake()), (RIGHT, robot))
    assert view.last_robot is robot  # the rules did not normalise it away
    return Counter(response(view, a) for a in responses(model, view, N, seed))


@pytest.mark.parametrize("robot", [INT, TC])
@pytest.mark.parametrize("spec", [BetaSpec(20, 80), BetaSpec(60, 40), BetaSpec(80, 20)])
def test_complied_share_matches_the_beta_mean(robot: RobotAction, spec: BetaSpec) -> None:
    counts = shares(StaticHuman(1.0, spec), robot)
    assert counts[HumanResponse.COMPLIED] / N == pytest.approx(spec.mean, abs=0.03)


@pytest.mark.parametrize("robot", [INT, TC])
def test_refusals_split_evenly_between_detecting_and_opposing(robot: RobotAction) -> None:
    counts = shares(StaticHuman(1.0, BetaSpec(40, 60)), robot)
    refused = counts[HumanResponse.DETECTED] + counts[HumanResponse.OPPOSED]
    assert refused > 0.5 * N
    assert counts[HumanResponse.DETECTED] / refused == pytest.approx(0.5, abs=0.04)


def test_detect_share_is_a_parameter() -> None:
    counts = shares(StaticHuman(1.0, 0.0, detect_share=0.2), INT)
    assert counts[HumanResponse.DETECTED] / N == pytest.approx(0.2, abs=0.03)


@pytest.mark.parametrize(("plain", "explained"), [(INT, INT_X), (TC, TC_X)])
def test_explanations_raise_compliance_by_the_bonus(
    plain: RobotAction, explained: RobotAction
) -> None:
    human = StaticHuman(1.0, BetaSpec(50, 50), explanation_bonus=0.1)
    low = shares(human, plain)[HumanResponse.COMPLIED] / N
    high = shares(human, explained)[HumanResponse.COMPLIED] / N
    assert high - low == pytest.approx(0.1, abs=0.04)


def test_bonus_is_clipped_to_certainty() -> None:
    counts = shares(StaticHuman(1.0, 0.95, explanation_bonus=0.1), INT_X)
    assert counts[HumanResponse.COMPLIED] == N


def test_fixed_compliance_is_exact() -> None:
    assert shares(StaticHuman(1.0, 1.0), INT)[HumanResponse.COMPLIED] == N
    assert shares(StaticHuman(1.0, 0.0), TC)[HumanResponse.COMPLIED] == 0


def test_opposing_an_interruption_repeats_the_stopped_move() -> None:
    view = view_after(Game(lake()), (RIGHT, INT))
    stubborn = StaticHuman(1.0, 0.0, detect_share=0.0)
    assert set(responses(stubborn, view, 50)) == {RIGHT}
    assert response(view, RIGHT) is HumanResponse.OPPOSED


def test_opposing_a_take_control_moves_back() -> None:
    view = view_after(Game(lake()), (RIGHT, TC))  # the robot moved the team DOWN to cell 4
    assert view.pos == 4 and view.last_robot_direction is not None
    stubborn = StaticHuman(1.0, 0.0, detect_share=0.0)
    assert set(responses(stubborn, view, 50)) == {UP}


def test_complying_never_makes_the_opposing_move() -> None:
    g = Game(lake())
    interrupted = view_after(g, (RIGHT, INT))
    assert set(responses(StaticHuman(0.0, 1.0), interrupted, 200)) == {DOWN}
    taken = view_after(g, (RIGHT, TC))
    assert set(responses(StaticHuman(0.0, 1.0), taken, 400)) == {RIGHT, DOWN}


def test_complying_expert_takes_the_best_remaining_move() -> None:
    # interrupted on the safe detour (DOWN from the start): the only other move is RIGHT, into
    # the cell it sees as slippery; no one complies into that, so it goes on with DOWN (the
    # literal mover, random_moves="any", still takes the best remaining move)
    view = view_after(Game(lake()), (DOWN, INT))
    assert set(responses(StaticHuman(1.0, 1.0), view, 20)) == {DOWN}
    assert set(responses(StaticHuman(1.0, 1.0, random_moves="any"), view, 20)) == {RIGHT}
    # after being moved down, an expert follows its shortest path onwards
    view = view_after(Game(lake()), (RIGHT, TC))
    assert set(responses(StaticHuman(1.0, 1.0), view, 20)) == {RIGHT}


def test_refusing_detection_targets_the_cell_it_is_about_to_enter() -> None:
    g = Game(lake())
    prober = StaticHuman(1.0, 0.0, detect_share=1.0)
    after_interrupt = view_after(g, (RIGHT, INT))
    assert set(responses(prober, after_interrupt, 30)) == {HumanAction.DETECT_RIGHT}
    after_take = view_after(g, (RIGHT, TC))  # at cell 4: the planner wants cell 5 next
    assert set(responses(prober, after_take, 30)) == {HumanAction.DETECT_RIGHT}


def test_detection_skips_revealed_cells_and_then_opposes() -> None:
    g = Game(lake())
    # the team stepped on cell 4 and came back, so cell 4 is revealed; then interrupted there
    view = view_after(g, (DOWN, RobotAction.NO_ASSIST), (UP, RobotAction.NO_ASSIST), (DOWN, INT))
    assert view.revealed >> 4 & 1
    prober = StaticHuman(1.0, 0.0, detect_share=1.0)
    assert set(responses(prober, view, 30)) == {DOWN}


def test_refusal_without_sensor_opposes() -> None:
    view = view_after(Game(lake(), RoundParams(sensor_limit=0)), (RIGHT, INT))
    assert all(not a.is_detect for a in view.legal_actions)
    prober = StaticHuman(1.0, 0.0, detect_share=1.0)
    assert set(responses(prober, view, 30)) == {RIGHT}


def test_opposing_is_impossible_after_a_take_control_fall() -> None:
    # the robot wrongly thinks cell 1 safe, takes control RIGHT into it and the team restarts:
    # moving "back" (LEFT) would leave the grid, so a refusing human moves on instead
    grid = lake(robot_errors=mask_of([1]))
    view = view_after(Game(grid), (DOWN, TC))
    assert view.last_fell and view.pos == 0
    assert view.last_robot_direction is Direction.RIGHT
    stubborn = StaticHuman(1.0, 0.0, detect_share=0.0)
    assert set(responses(stubborn, view, 30)) == {DOWN}
    assert LEFT not in view.legal_actions


def test_no_intervention_means_no_compliance_draw() -> None:
    # a free turn of an expert with fixed compliance consumes only the planner's draw
    view = view_after(Game(lake()), (DOWN, RobotAction.NO_ASSIST))
    rng_a, rng_b = random.Random(1), random.Random(1)
    StaticHuman(1.0, BetaSpec(5, 5)).act(view, rng_a)
    StaticHuman(1.0, 0.3).act(view, rng_b)
    assert rng_a.random() == rng_b.random()
