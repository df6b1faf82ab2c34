"""Generated maps with a winding safe route (``route_length``): the paper's kind of map, where
holes and slippery ice leave one long way, not the open 14-move walk of scattered cells."""

from __future__ import annotations

import random

import pytest

from backend.domain.errors import DomainError
from backend.domain.generator import generate_map, generate_map_set
from backend.domain.grid import Layout, cells_of
from backend.domain.mapfile import check_reachable
from backend.domain.routes import cut_shortcuts, shortest_path, winding_route
from backend.study.definitions.sections import GeneratedMapsConfig

LAYOUT = Layout(name="R", n_rows=8, n_cols=8, start=0, goal=63, holes=0)


@pytest.mark.parametrize("length", [14, 16, 22, 30])
def test_a_route_has_the_length_asked_for_and_never_touches_itself(length: int) -> None:
    route = winding_route(random.Random(length), LAYOUT, length)
    assert route is not None and len(route) - 1 == length
    assert route[0] == LAYOUT.start and route[-1] == LAYOUT.goal
    assert len(set(route)) == len(route)
    position = {cell: i for i, cell in enumerate(route)}
    for i, cell in enumerate(route):
        touching = [position[n] for n in LAYOUT.neighbours(cell) if n in position]
        assert sorted(touching) == [j for j in (i - 1, i + 1) if 0 <= j < len(route)]


def test_impossible_lengths_give_no_route() -> None:
    assert winding_route(random.Random(0), LAYOUT, 15) is None  # wrong parity
    assert winding_route(random.Random(0), LAYOUT, 12) is None  # shorter than the distance


def test_cutting_the_shortcuts_makes_the_route_the_shortest_way_mostly() -> None:
    rng = random.Random(7)
    results = []
    for _ in range(30):
        route = winding_route(rng, LAYOUT, 20)
        assert route is not None
        walls = cut_shortcuts(rng, LAYOUT, route, set(), 18)
        assert len(walls) <= 18 and not walls & set(route)
        path = shortest_path(LAYOUT, walls, rng)
        assert path is not None  # the route itself stays open
        results.append(len(path) - 1)
    assert max(results) == 20  # never longer than the route
    assert sum(r == 20 for r in results) >= 15  # and usually the way to go


def test_route_maps_are_long_like_the_papers_and_keep_the_counts() -> None:
    options = GeneratedMapsConfig().generator_options()
    maps = generate_map_set(60, seed="routes", **options)
    lengths = [check_reachable(g, g.name) for g in maps]
    assert min(lengths) >= 16 and max(lengths) <= 30  # draws that stay shorter are redrawn
    # the paper's maps average 22.6 moves; scattered cells almost always give 14
    assert 19 <= sum(lengths) / len(lengths) <= 25
    for grid in maps:
        assert len(list(cells_of(grid.layout.holes))) == 9
        assert len(list(cells_of(grid.slippery))) == 9
        assert len(list(cells_of(grid.human_errors & grid.layout.fog))) == 6
    scattered = generate_map_set(60, seed="routes")
    assert sum(check_reachable(g, g.name) for g in scattered) / 60 < 15


def test_each_agent_usually_sees_a_cell_of_the_true_way_as_slippery() -> None:
    options = GeneratedMapsConfig().generator_options()
    seen_blocked = {"human": 0, "robot": 0}
    maps = generate_map_set(40, seed="blocked", **options)
    for grid in maps:
        route = shortest_path(grid.layout, set(cells_of(grid.layout.holes | grid.slippery)),
                              random.Random(0))
        assert route is not None
        for who, errors in (("human", grid.human_errors), ("robot", grid.robot_errors)):
            false_positives = errors & ~grid.slippery
            seen_blocked[who] += any(false_positives >> c & 1 for c in route)
    assert seen_blocked["human"] >= 32 and seen_blocked["robot"] >= 32


def test_the_same_seed_gives_the_same_route_map() -> None:
    options = GeneratedMapsConfig().generator_options()
    a = generate_map(rng=random.Random(99), **options)
    b = generate_map(rng=random.Random(99), **options)
    assert a == b


@pytest.mark.parametrize("route_length", [(20, 10), (0, 20), (15, 15), (100, 120)])
def test_bad_route_lengths_are_refused(route_length: tuple[int, int]) -> None:
    with pytest.raises(DomainError, match="route_length"):
        generate_map(rng=random.Random(0), route_length=route_length)


def test_like_the_papers_maps_neither_agent_sees_the_way() -> None:
    """On the paper's maps each agent's own view either shows no way to the goal or a way
    through slippery ice it believes safe (robot: 8 of 10 no way; human: 6 of 10)."""
    options = GeneratedMapsConfig().generator_options()
    maps = generate_map_set(60, seed="views", **options)
    cut_off = {"human": 0, "robot": 0}
    knows_the_way = 0
    for grid in maps:
        lay = grid.layout
        for who, seen in (("human", grid.human_perceived_slippery),
                          ("robot", grid.robot_perceived_slippery)):
            way = shortest_path(lay, set(cells_of(lay.holes | seen)), random.Random(0))
            if way is None:
                cut_off[who] += 1
            elif not any(grid.slippery >> c & 1 for c in way):
                knows_the_way += 1  # its own view gives a safe way
    assert 0.6 <= cut_off["robot"] / 60 <= 0.95
    assert 0.35 <= cut_off["human"] / 60 <= 0.8
    assert knows_the_way <= 6  # of 120 views
