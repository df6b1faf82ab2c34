"""The heuristic robot: when it intervenes, and that it cedes to a persistent human."""

from __future__ import annotations

import random

import pytest

from backend.domain import (
    Direction,
    Game,
    HumanAction,
    RobotAction,
    RoundParams,
    resolve_turn,
    robot_view,
)
from backend.domain.errors import DomainError
from backend.policies import HeuristicPolicy, NoAssistPolicy, RobotPolicy
from tests.gridmaker import make_grid

UP, RIGHT, DOWN, LEFT = (HumanAction.move(d) for d in Direction)
TERRAIN = ["BFFF", "FHSF", "FFFF", "SFHG"]
RNG = random.Random(0)


def decide(policy: HeuristicPolicy, game: Game, state, action):  # type: ignore[no-untyped-def]
    return policy.decide(robot_view(game, state, action), RNG).action


def walk(game: Game, *moves: HumanAction):  # type: ignore[no-untyped-def]
    s = game.initial_state()
    for m in moves:
        s = resolve_turn(game, s, m, RobotAction.NO_ASSIST).after
    return s


def test_policies_satisfy_the_protocol() -> None:
    assert isinstance(NoAssistPolicy(), RobotPolicy)
    assert isinstance(HeuristicPolicy(RobotAction.INTERRUPT), RobotPolicy)


def test_intervenes_on_hole_and_believed_slippery() -> None:
    game = Game(make_grid(TERRAIN))
    policy = HeuristicPolicy(RobotAction.INTERRUPT_EXPLAIN)
    at_01 = walk(game, RIGHT)
    assert decide(policy, game, at_01, DOWN) == RobotAction.INTERRUPT_EXPLAIN  # hole
    at_02 = walk(game, RIGHT, RIGHT)
    assert decide(policy, game, at_02, DOWN) == RobotAction.INTERRUPT_EXPLAIN  # slippery
    assert decide(policy, game, at_02, RIGHT) == RobotAction.NO_ASSIST  # on the shortest path


def test_robot_errors_drive_its_judgement() -> None:
    # the robot misses the slippery (1,2): no intervention, and the team falls
    game = Game(make_grid(TERRAIN, robot_errors=[(1, 2)]))
    policy = HeuristicPolicy(RobotAction.INTERRUPT)
    at_02 = walk(game, RIGHT, RIGHT)
    assert decide(policy, game, at_02, DOWN) == RobotAction.NO_ASSIST


def test_longer_path_trigger_with_k_and_cap() -> None:
    game = Game(make_grid(["BFFF", "FFFF", "FFFF", "FFFG"]))
    s = game.initial_state()
    strict = HeuristicPolicy(RobotAction.INTERRUPT, k=0, max_path_interventions=2)
    # from the start every first move is on a shortest path; LEFT is illegal, so go right then
    s = resolve_turn(game, s, RIGHT, RobotAction.NO_ASSIST).after
    assert decide(strict, game, s, LEFT) == RobotAction.INTERRUPT  # moves away: +2 longer
    lenient = HeuristicPolicy(RobotAction.INTERRUPT, k=2)
    assert decide(lenient, game, s, LEFT) == RobotAction.NO_ASSIST
    # the cap: after two path-length interventions it stops
    assert decide(strict, game, s, LEFT) == RobotAction.INTERRUPT
    assert decide(strict, game, s, LEFT) == RobotAction.NO_ASSIST
    strict.reset()
    assert decide(strict, game, s, LEFT) == RobotAction.INTERRUPT


def test_cedes_when_the_human_persists_and_after_detection() -> None:
    game = Game(make_grid(TERRAIN))
    policy = HeuristicPolicy(RobotAction.INTERRUPT)
    s = walk(game, RIGHT)
    first = decide(policy, game, s, DOWN)
    assert first == RobotAction.INTERRUPT
    s = resolve_turn(game, s, DOWN, first).after
    # the human repeats the move: the heuristic lets it through (and the team falls)
    second = decide(policy, game, s, DOWN)
    assert second == RobotAction.NO_ASSIST
    out = resolve_turn(game, s, DOWN, second)
    assert out.fell
    # right after a detection it does not intervene either
    s = walk(game, RIGHT)
    s = resolve_turn(game, s, HumanAction.DETECT_RIGHT, RobotAction.NO_ASSIST).after
    assert decide(policy, game, s, DOWN) == RobotAction.NO_ASSIST


def test_never_intervenes_on_detection() -> None:
    game = Game(make_grid(TERRAIN), RoundParams())
    policy = HeuristicPolicy(RobotAction.TAKE_CONTROL)
    s = walk(game, RIGHT)
    assert decide(policy, game, s, HumanAction.DETECT_DOWN) == RobotAction.NO_ASSIST


def test_style_must_intervene() -> None:
    with pytest.raises(DomainError):
        HeuristicPolicy(RobotAction.NO_ASSIST)
    with pytest.raises(DomainError):
        HeuristicPolicy(RobotAction.INTERRUPT, k=-1)
    assert HeuristicPolicy(RobotAction.TAKE_CONTROL_EXPLAIN).describe()["explain"] is True
