"""The robot's own way when it believes the goal cut off: across as few cells it believes
slippery as it can (``RoundParams.cut_off_crosses_fewest``), not simply the shortest way."""

from __future__ import annotations

from backend.domain import Direction, Game, RobotAction, RoundParams, resolve_turn
from backend.domain.paths import UNREACHABLE, DistanceOracle
from backend.map_library import load_maps
from tests.gridmaker import make_grid

# Both ways to the goal cross slippery cells: the short one (right) two, the long one (down)
# one. The robot sees the whole map correctly, so it believes the goal cut off.
TERRAIN = ["BSSF", "FHHF", "FHHF", "FHHG", "SFFF"]


def seen_everything(game: Game):  # type: ignore[no-untyped-def]
    full = (1 << game.layout.size) - 1
    return game.initial_state()._replace(robot_seen=full, human_seen=full)


def test_a_robot_that_believes_the_goal_cut_off_crosses_the_fewest_believed_cells() -> None:
    grid = make_grid(TERRAIN)
    game = Game(grid)
    state = seen_everything(game)
    assert game.oracle.distances(grid.layout.holes | grid.slippery)[state.pos] >= UNREACHABLE
    assert game.robot_direction(state) is Direction.DOWN  # one slippery cell, 8 moves
    earlier = Game(grid, RoundParams(cut_off_crosses_fewest=False))
    assert earlier.robot_direction(state) is Direction.RIGHT  # the shortest: two of them


def test_the_robot_walks_that_way_into_its_one_believed_cell() -> None:
    grid = make_grid(TERRAIN)
    game = Game(grid)
    state = seen_everything(game)
    entered = []
    while not state.falls and len(entered) < 20:
        robot_dir = game.robot_direction(state)
        human = next(a for a in game.legal_human_actions(state)
                     if not a.is_detect and a.direction != robot_dir)
        out = resolve_turn(game, state, int(human), int(RobotAction.TAKE_CONTROL))
        entered.append(out.target)
        state = out.after
    assert entered == [4, 8, 12, 16]  # down the left side, not across the two on the right


def test_crossing_nothing_soft_is_the_plain_shortest_path() -> None:
    layout = load_maps()["MAP4"].layout
    oracle = DistanceOracle(layout)
    for blocked in (layout.holes, layout.holes | 0b1110 << 8, layout.holes | 1 << 20):
        assert oracle.distances_crossing_fewest(blocked, 0) == oracle.distances(blocked)


def test_values_fall_by_one_along_the_way_and_count_each_soft_cell_as_a_whole_map() -> None:
    grid = make_grid(TERRAIN)
    oracle = DistanceOracle(grid.layout)
    values = oracle.distances_crossing_fewest(grid.layout.holes, grid.slippery)
    price = grid.layout.size + 1
    assert values[0] == 8 + price  # 8 moves, one of them onto a slippery cell
    assert values[16] == 4 + price  # the soft cell counts itself
    assert values[grid.layout.goal] == 0
