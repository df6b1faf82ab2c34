"""Audit of the robot's take-control move over the shipped maps and many seeded states: while
its own map (holes and the cells it believes slippery avoided) has a way to the goal, the move
never enters a hole or a cell it believes slippery; where it has none (the goal looks cut off),
the move never enters a hole or a cell known to be slippery (a fall or the sensor showed it)."""

from __future__ import annotations

from collections import Counter

import pytest

from backend.domain import UNREACHABLE, Game, RoundParams
from backend.domain.rules import WorldState
from tests.domain.seeded_turns import seeded_states, shipped_maps


def entered(game: Game, state: WorldState) -> int:
    return game.layout.step_table[state.pos][game.robot_direction(state)]


def audit(params: RoundParams | None) -> tuple[Counter[str], list[str]]:
    seen: Counter[str] = Counter()
    bad: list[str] = []
    for game, state in seeded_states(params):
        holes, believed = game.layout.holes, game.robot_believed(state)
        known = state.revealed & game.grid.slippery
        target = entered(game, state)
        has_way = game.oracle.distances(holes | believed)[state.pos] < UNREACHABLE
        seen["safe way" if has_way else "cut off"] += 1
        avoid = holes | believed if has_way else holes | known
        if avoid >> target & 1:
            bad.append(f"{game.layout.name} at {state.pos}: enters {target} "
                       f"({'has' if has_way else 'no'} safe way)")
        if not has_way and believed >> target & 1:
            seen["cut off, crosses a believed cell"] += 1
    return seen, bad


@pytest.mark.parametrize("params", [None, RoundParams(cut_off_crosses_fewest=False)],
                         ids=["crosses-fewest", "earlier-cut-off-way"])
def test_the_take_control_move_avoids_what_the_robot_believes_and_knows(
        params: RoundParams | None) -> None:
    seen, bad = audit(params)
    assert bad == []
    # the walks reach both kinds of state, and cut-off crossings of believed cells
    assert seen["safe way"] > 10_000 and seen["cut off"] > 100
    assert seen["cut off, crosses a believed cell"] > 10


def test_every_shipped_map_is_audited() -> None:
    names = {grid.name for grid in shipped_maps()}
    assert len(names) >= 14 and {f"MAP{i}" for i in range(14)} <= names
