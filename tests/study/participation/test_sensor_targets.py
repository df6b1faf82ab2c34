"""The sensor is offered, and accepted, only where a check can tell the participant something:
never a hole, the start or the goal, nor a cell whose truth their own board already shows
(walked on, fallen into, checked). Judged on the participant's board, never on the truth, so
neither the offer nor a refusal reveals a hidden slippery cell."""

from __future__ import annotations

from typing import Any

import pytest

from backend.db.models import Round
from backend.domain import Direction, Game, HumanAction, RobotAction, resolve_turn
from backend.domain.rules import WorldState
from backend.domain.views import human_view, informative_actions, sensor_known_reason
from backend.study.decisions.engine import grid_for
from backend.study.errors import InvalidRequest
from backend.study.participation import game as server_game
from tests.gridmaker import make_grid

UP, RIGHT, DOWN, LEFT = (HumanAction.move(d) for d in Direction)
NA = int(RobotAction.NO_ASSIST)

#  B F F F      0  1  2  3
#  F H S F      4  5  6  7
#  F F F F      8  9 10 11
#  S F H G     12 13 14 15
TERRAIN = ["BFFF", "FHSF", "FFFF", "SFHG"]


def play(game: Game, *actions: HumanAction) -> WorldState:
    state = game.initial_state()
    for action in actions:
        state = resolve_turn(game, state, int(action), NA).after
    return state


def detect_targets(game: Game, state: WorldState) -> dict[str, str | None]:
    """For each in-map direction: why the sensor can tell nothing there (None: it can)."""
    lay = game.layout
    found = {}
    for d in Direction:
        cell = lay.step_table[state.pos][d]
        if cell >= 0:
            found[d.name.lower()] = sensor_known_reason(lay, state.revealed, state.visited, cell)
    return found


def offered(game: Game, state: WorldState) -> set[str]:
    return {a.direction.name.lower() for a in human_view(game, state).legal_actions
            if a.is_detect}


def test_holes_the_start_the_goal_and_known_cells_are_never_offered() -> None:
    game = Game(make_grid(TERRAIN))
    start = game.initial_state()
    assert detect_targets(game, start) == {"right": None, "down": None}
    at_1 = play(game, RIGHT)
    assert detect_targets(game, at_1) == {"right": None, "down": "hole", "left": "start"}
    assert offered(game, at_1) == {"right"}
    checked = play(game, RIGHT, HumanAction.detect(Direction.RIGHT))
    assert detect_targets(game, checked)["right"] == "known"  # the sensor already showed it
    assert offered(game, checked) == set()
    at_11 = play(game, RIGHT, RIGHT, RIGHT, DOWN, DOWN)
    assert detect_targets(game, at_11) == {"up": "visited", "down": "goal", "left": None}
    assert offered(game, at_11) == {"left"}
    fell = play(game, RIGHT, RIGHT, DOWN)  # slipped on 6: its truth is known from then on
    back_at_2 = play(game, RIGHT, RIGHT, DOWN, RIGHT, RIGHT)
    assert fell.pos == 0 and fell.falls == 1 and back_at_2.pos == 2
    assert detect_targets(game, back_at_2)["down"] == "known"
    # moves are untouched: only the sensor's pointless checks leave the list
    assert ({a for a in game.legal_human_actions(at_1) if not a.is_detect}
            == {a for a in informative_actions(game, at_1) if not a.is_detect})


def test_what_is_offered_does_not_depend_on_the_truth() -> None:
    # the same board for the participant: cell 2 is safe on one map, slippery on the other
    # (a false negative: they see it as safe), so the offer must be the same on both
    safe = Game(make_grid(TERRAIN))
    slippery = Game(make_grid(["BFSF", "FHSF", "FFFF", "SFHG"], human_errors=[(0, 2)]))
    for moves in ((), (RIGHT,), (DOWN,), (DOWN, RIGHT)):
        a, b = play(safe, *moves), play(slippery, *moves)
        assert server_game.board_state(safe, a) == server_game.board_state(slippery, b)
        assert human_view(safe, a).legal_actions == human_view(slippery, b).legal_actions


def test_the_board_shows_checked_and_known_cells() -> None:
    game = Game(make_grid(TERRAIN))
    state = play(game, RIGHT, HumanAction.detect(Direction.RIGHT), RIGHT,
                 HumanAction.detect(Direction.DOWN))
    board = server_game.board_state(game, state)
    assert board["checked_safe"] == []  # 2 was checked safe, then walked on: it is visited
    assert board["known_slippery"] == [6]
    assert 6 in board["believed_slippery"] and 2 in board["visited"]
    state = play(game, DOWN, HumanAction.detect(Direction.DOWN))
    board = server_game.board_state(game, state)
    assert board["checked_safe"] == [8] and board["known_slippery"] == []
    assert "detect_down" not in board["legal_actions"]
    assert board["detection_steps"] == game.params.detection_steps


def _round(map_name: str = "SMALL3", **rules: Any) -> Round:
    rules = {"max_steps": 50, "sensor_limit": 3, **rules}
    return Round(id=1, participant_id=1, kind="main", status="playing", last_seq=0, turns=0,
                 map_name=map_name, rules=rules, seed=7, policy_settings={"policy": "no_assist"},
                 policy_state={}, world=server_game.initial_world(grid_for(map_name), rules))


def test_begin_turn_refuses_a_pointless_check_and_changes_nothing() -> None:
    round_ = _round()  # SMALL3: the start (12) has ice above (8) and a hole on its right (13)
    world, seq = list(round_.world), round_.last_seq
    with pytest.raises(InvalidRequest) as refused:
        server_game.begin_turn(round_, seq=1, action="detect", direction="right")
    error = refused.value
    assert error.code == "sensor_target_known"
    assert error.detail["reason"] == "hole" and error.detail["cell"] == 13
    assert "detect_right" not in error.detail["legal_actions"]
    assert "detect_up" in error.detail["legal_actions"]
    assert error.message.startswith("The sensor cannot tell you anything new")
    assert round_.world == world and round_.last_seq == seq and round_.turns == 0
    pending = server_game.begin_turn(round_, seq=1, action="detect", direction="up")
    assert isinstance(pending, server_game.PendingTurn)
    # a move into the hole is still the participant's to propose
    assert isinstance(server_game.begin_turn(round_, seq=1, action="move", direction="right"),
                      server_game.PendingTurn)


def test_rule_errors_come_first_and_list_what_the_board_offers() -> None:
    round_ = _round(sensor_limit=0)
    with pytest.raises(InvalidRequest) as refused:
        server_game.begin_turn(round_, seq=1, action="detect", direction="right")
    assert refused.value.code == "illegal_action"
    assert refused.value.detail["legal_actions"] == ["move_up", "move_right"]
