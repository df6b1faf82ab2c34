"""The paper's intervention rules: no intervention right after an interruption or a detection.

``RoundParams.cede_after_interruption`` and ``cede_after_detection`` (both on by default) make
the rules carry out any intervention on those turns as no-assist; ``Game.can_intervene`` and
``RobotView.can_intervene`` tell a policy beforehand.
"""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from backend.domain import (
    Direction,
    Game,
    GridMap,
    HumanAction,
    InterventionKind,
    RobotAction,
    RoundParams,
    WorldState,
    resolve_turn,
    robot_view,
)
from backend.domain.turns import TurnOutcome
from tests.domain.test_properties import grids
from tests.gridmaker import make_grid

UP, RIGHT, DOWN, LEFT = (HumanAction.move(d) for d in Direction)
D_RIGHT = HumanAction.DETECT_RIGHT
NA, INT, TC = RobotAction.NO_ASSIST, RobotAction.INTERRUPT, RobotAction.TAKE_CONTROL
INTERVENTIONS = [a for a in RobotAction if a.intervenes]
OFF = RoundParams(cede_after_interruption=False, cede_after_detection=False)

#  B F F F
#  F H S F
#  F F F F
#  S F H G
TERRAIN = ["BFFF", "FHSF", "FFFF", "SFHG"]


def game_with(params: RoundParams | None = None) -> Game:
    return Game(make_grid(TERRAIN), params)


def after(game: Game, *turns: tuple[int, int]) -> WorldState:
    state = game.initial_state()
    for human, robot in turns:
        state = resolve_turn(game, state, human, robot).after
    return state


def assert_carried_out_as_no_assist(game: Game, state: WorldState, human: HumanAction,
                                    robot: RobotAction) -> TurnOutcome:
    """The turn is exactly the no-assist turn: the move happens, costs 1 step, and the
    participant is told only what they did."""
    out = resolve_turn(game, state, human, robot)
    plain = resolve_turn(game, state, human, NA)
    assert out.robot_action is robot  # what the robot chose is kept
    assert out.effective_robot_action is NA and out.after.prev_robot == NA
    assert out.robot_direction is None
    assert out.pos_after == plain.pos_after == game.layout.step_table[state.pos][human.direction]
    assert out.step_cost == 1 and out.reward == plain.reward and out.after == plain.after
    assert out.message == plain.message
    assert out.message.kind is InterventionKind.NONE
    assert out.message.text == f"You moved {human.direction.label}."
    assert out.message.reason is None and out.message.explanation is None
    assert not game.can_intervene(state)
    assert not robot_view(game, state, human).can_intervene
    return out


# --- with the paper's defaults ---------------------------------------------------------------
def test_the_rules_are_on_by_default() -> None:
    params = RoundParams()
    assert params.cede_after_interruption and params.cede_after_detection
    game = game_with()
    assert game.can_intervene(game.initial_state())
    assert robot_view(game, game.initial_state(), DOWN).can_intervene


@pytest.mark.parametrize("first", [INT, RobotAction.INTERRUPT_EXPLAIN])
@pytest.mark.parametrize("robot", INTERVENTIONS)
def test_no_intervention_right_after_an_interruption(first: RobotAction,
                                                     robot: RobotAction) -> None:
    game = game_with()
    # the robot would take control towards RIGHT, so a DOWN it takes over is a real one
    state = after(game, (DOWN, first))
    assert state.pos == 0 and state.prev_robot == first
    out = assert_carried_out_as_no_assist(game, state, DOWN, robot)
    assert out.pos_after == 4  # the persistent participant's move went through


@pytest.mark.parametrize("robot", INTERVENTIONS)
def test_no_intervention_right_after_a_detection(robot: RobotAction) -> None:
    game = game_with()
    state = after(game, (D_RIGHT, NA))
    assert state.prev_human == D_RIGHT
    assert_carried_out_as_no_assist(game, state, DOWN, robot)


def test_the_robot_may_intervene_again_once_the_team_moved() -> None:
    game = game_with()
    state = after(game, (DOWN, INT), (DOWN, INT))  # the second one was carried out
    assert state.pos == 4 and state.prev_robot == NA
    assert game.can_intervene(state)
    out = resolve_turn(game, state, DOWN, INT)
    assert out.effective_robot_action is INT and out.pos_after == 4


def test_take_control_after_take_control_still_takes_effect() -> None:
    game = game_with()
    first = resolve_turn(game, game.initial_state(), DOWN, TC)  # the robot moves RIGHT
    assert first.effective_robot_action is TC and first.pos_after == 1
    state = first.after
    assert game.can_intervene(state) and robot_view(game, state, DOWN).can_intervene
    robot_dir = game.robot_direction(state)
    human = next(a for a in game.legal_human_actions(state)
                 if not a.is_detect and a.direction != robot_dir)
    second = resolve_turn(game, state, human, RobotAction.TAKE_CONTROL_EXPLAIN)
    assert second.effective_robot_action is RobotAction.TAKE_CONTROL_EXPLAIN
    assert second.robot_direction == robot_dir
    assert second.message.kind is InterventionKind.TAKE_CONTROL
    assert "took control" in second.message.text


def test_an_interruption_after_a_take_control_takes_effect() -> None:
    game = game_with()
    state = after(game, (DOWN, TC))
    out = resolve_turn(game, state, RIGHT, INT)
    assert out.effective_robot_action is INT and out.pos_after == out.pos_before
    assert "stopped" in out.message.text


# --- each rule can be turned off -------------------------------------------------------------
@pytest.mark.parametrize("robot", INTERVENTIONS)
def test_with_the_rules_off_an_intervention_after_an_interruption_takes_effect(
        robot: RobotAction) -> None:
    for params in (OFF, RoundParams(cede_after_interruption=False)):
        game = game_with(params)
        state = after(game, (DOWN, INT))
        assert game.can_intervene(state) and robot_view(game, state, DOWN).can_intervene
        out = resolve_turn(game, state, DOWN, robot)
        assert out.effective_robot_action is robot
        if robot.kind is InterventionKind.INTERRUPT:  # stopped the same move twice in a row
            assert out.pos_after == 0 and out.step_cost == params.interruption_steps
            assert "stopped your move down" in out.message.text
        else:
            assert out.robot_direction == Direction.RIGHT and out.pos_after == 1
            assert "took control" in out.message.text


@pytest.mark.parametrize("robot", INTERVENTIONS)
def test_with_the_rules_off_an_intervention_after_a_detection_takes_effect(
        robot: RobotAction) -> None:
    for params in (OFF, RoundParams(cede_after_detection=False)):
        game = game_with(params)
        state = after(game, (D_RIGHT, NA))
        assert game.can_intervene(state) and robot_view(game, state, DOWN).can_intervene
        assert resolve_turn(game, state, DOWN, robot).effective_robot_action is robot


def test_each_rule_is_independent_of_the_other() -> None:
    only_detection = game_with(RoundParams(cede_after_interruption=False))
    assert only_detection.can_intervene(after(only_detection, (DOWN, INT)))
    assert_carried_out_as_no_assist(only_detection, after(only_detection, (D_RIGHT, NA)),
                                    DOWN, INT)
    only_interruption = game_with(RoundParams(cede_after_detection=False))
    assert only_interruption.can_intervene(after(only_interruption, (D_RIGHT, NA)))
    assert_carried_out_as_no_assist(only_interruption, after(only_interruption, (DOWN, INT)),
                                    DOWN, TC)


def test_a_detection_is_never_intervened_on_whatever_the_rules() -> None:
    for params in (RoundParams(), OFF):
        game = game_with(params)
        state = game.initial_state()
        assert game.can_intervene(state)  # the next move could be stopped ...
        assert not robot_view(game, state, D_RIGHT).can_intervene  # ... but not a detection
        assert resolve_turn(game, state, D_RIGHT, INT).effective_robot_action is NA


# --- what step does agrees with what the views say -------------------------------------------
rule_flags = st.builds(RoundParams, max_steps=st.integers(5, 40),
                       cede_after_interruption=st.booleans(),
                       cede_after_detection=st.booleans())


@settings(max_examples=200, deadline=None)
@given(grid=grids(), params=rule_flags, data=st.data())
def test_can_intervene_agrees_with_step_over_random_play(grid: GridMap, params: RoundParams,
                                                         data: st.DataObject) -> None:
    game = Game(grid, params)
    state = game.initial_state()
    for _ in range(40):
        if state.done:
            break
        human = data.draw(st.sampled_from(game.legal_human_actions(state)))
        robot = data.draw(st.sampled_from(list(RobotAction)))
        view = robot_view(game, state, human)
        blocked = ((params.cede_after_interruption
                    and RobotAction(state.prev_robot).kind is InterventionKind.INTERRUPT)
                   or (params.cede_after_detection and state.prev_human >= 4))
        assert game.can_intervene(state) is not blocked
        assert view.can_intervene is (not human.is_detect and game.can_intervene(state))
        out = resolve_turn(game, state, human, robot)
        fast, reward = game.step(state, int(human), int(robot))
        assert fast == out.after and reward == out.reward.total
        same_move = robot.kind is InterventionKind.TAKE_CONTROL \
            and view.robot_direction == human.direction
        assert out.effective_robot_action.intervenes is (
            robot.intervenes and view.can_intervene and not same_move)
        if robot.intervenes and not view.can_intervene:
            plain = resolve_turn(game, state, human, NA)
            assert (out.after, out.reward, out.message) == (plain.after, plain.reward,
                                                            plain.message)
        # never two interventions in a row unless the team moved (take-control) in between
        if params.cede_after_interruption and out.effective_robot_action.intervenes:
            assert RobotAction(state.prev_robot).kind is not InterventionKind.INTERRUPT
        state = out.after
