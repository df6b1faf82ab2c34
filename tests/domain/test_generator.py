"""The seeded map generator: determinism, reachability, counts and argument checks."""

from __future__ import annotations

import random
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from backend.domain.errors import DomainError, MapError
from backend.domain.generator import generate_map, generate_map_set
from backend.domain.grid import GridMap
from backend.domain.mapfile import check_reachable


def popcount(mask: int) -> int:
    return bin(mask).count("1")


def test_same_seed_gives_the_same_maps() -> None:
    assert generate_map_set(5, seed=42) == generate_map_set(5, seed=42)
    a = generate_map(rng=random.Random(7))
    b = generate_map(rng=random.Random(7))
    assert a == b


def test_different_seeds_give_different_maps() -> None:
    a = generate_map_set(5, seed=1)
    b = generate_map_set(5, seed=2)
    assert all(x.layout != y.layout or x.slippery != y.slippery for x, y in zip(a, b, strict=True))
    assert generate_map(rng=random.Random(1)) != generate_map(rng=random.Random(2))


def test_two_hundred_maps_are_reachable_distinct_and_paper_like() -> None:
    maps = generate_map_set(200, seed=2024)
    assert len(maps) == 200
    assert [g.name for g in maps[:3]] == ["GEN0", "GEN1", "GEN2"]
    contents = {(g.layout.holes, g.layout.fog, g.slippery, g.human_errors, g.robot_errors)
                for g in maps}
    assert len(contents) == 200
    for grid in maps:
        lay = grid.layout
        assert check_reachable(grid, grid.name) >= 14  # Manhattan distance on 8x8
        assert (lay.n_rows, lay.n_cols, lay.start, lay.goal) == (8, 8, 0, 63)
        assert popcount(lay.holes) == 9
        assert popcount(grid.slippery) == 9
        assert popcount(lay.fog) == 25
        assert not lay.fog & ((1 << lay.start) | (1 << lay.goal))
        assert popcount(grid.human_errors) == 7
        assert popcount(grid.robot_errors) == 5
        assert popcount(grid.human_errors & lay.fog) == 6
        assert popcount(grid.false_negatives(grid.human_errors)) == 4  # 3.5 rounds up
        assert popcount(grid.false_negatives(grid.robot_errors)) == 3
        assert "Set seed 2024" in grid.notes


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32),
    rows=st.integers(2, 10),
    cols=st.integers(2, 10),
    holes=st.sampled_from([0.0, 0.1, 0.2]),
    slippery=st.sampled_from([0.0, 0.1, 0.2]),
    fog=st.sampled_from([0.0, 0.3, 0.6]),
)
def test_counts_are_honoured_for_any_size(
    seed: int, rows: int, cols: int, holes: float, slippery: float, fog: float
) -> None:
    free = rows * cols - 2
    n_fog = int(fog * free + 0.5)
    n_slip = int(slippery * free + 0.5)
    n_human = min(2, n_slip)  # every human error a false negative: fits whenever slippery fit
    in_fog = min(n_human, n_fog)
    try:
        grid = generate_map(
            rng=random.Random(seed), n_rows=rows, n_cols=cols, hole_density=holes,
            slippery_density=slippery, fog_fraction=fog, n_human_errors=n_human,
            n_robot_errors=0, human_errors_in_fog=in_fog / n_human if n_human else 0.0,
            false_negative_fraction=1.0, max_attempts=200,
        )
    except MapError as exc:  # tiny dense maps may have no reachable layout at all
        assert "no map with a reachable goal" in str(exc)
        return
    assert popcount(grid.layout.holes) == int(holes * free + 0.5)
    assert popcount(grid.slippery) == n_slip
    assert popcount(grid.layout.fog) == n_fog
    assert popcount(grid.human_errors) == n_human
    assert popcount(grid.human_errors & grid.layout.fog) == in_fog
    assert grid.human_errors & ~grid.slippery == 0
    check_reachable(grid, grid.name)


def test_custom_start_goal_and_small_grid() -> None:
    grid = generate_map(rng=random.Random(3), n_rows=4, n_cols=5, start=(3, 0), goal=(0, 4),
                        n_human_errors=2, n_robot_errors=1, human_errors_in_fog=0.5,
                        name="SMALLGEN", notes="custom")
    lay = grid.layout
    assert (lay.start, lay.goal) == (lay.cell(3, 0), lay.cell(0, 4))
    assert (grid.name, grid.notes) == ("SMALLGEN", "custom")
    assert popcount(grid.human_errors) == 2
    assert popcount(grid.robot_errors) == 1


def test_zero_errors_and_no_fog() -> None:
    grid = generate_map(rng=random.Random(0), fog_fraction=0.0, n_human_errors=0,
                        n_robot_errors=0, human_errors_in_fog=0.0)
    assert (grid.layout.fog, grid.human_errors, grid.robot_errors) == (0, 0, 0)


def test_impossible_density_fails_after_bounded_attempts() -> None:
    with pytest.raises(MapError, match=r"^GENERATED: no map with a reachable goal in 30 attempts"):
        generate_map(rng=random.Random(0), hole_density=0.9, slippery_density=0.05,
                     n_human_errors=2, n_robot_errors=1, human_errors_in_fog=0.5,
                     max_attempts=30)


def test_unsatisfiable_fog_split_is_reported_as_such() -> None:
    # two slippery cells and three fogged cells on 100: both slippery ones in fog is rare
    with pytest.raises(MapError, match="no layout had room for 2 of 2 human errors in fog"):
        generate_map(rng=random.Random(0), n_rows=10, n_cols=10, slippery_density=0.02,
                     fog_fraction=0.03, n_human_errors=2, n_robot_errors=0,
                     human_errors_in_fog=1.0, false_negative_fraction=1.0, max_attempts=20)


def test_set_reports_too_few_distinct_maps() -> None:
    # a 2x2 map with nothing on it has exactly one possible layout
    with pytest.raises(MapError, match="found only 1 distinct maps of 2"):
        generate_map_set(2, seed=1, n_rows=2, n_cols=2, hole_density=0.0,
                         slippery_density=0.0, fog_fraction=0.0, n_human_errors=0,
                         n_robot_errors=0, human_errors_in_fog=0.0)


def test_empty_set() -> None:
    assert generate_map_set(0, seed=5) == []


def test_set_passes_options_through() -> None:
    maps = generate_map_set(3, seed="demo", name_prefix="D", n_rows=5, n_cols=5,
                            n_human_errors=2, n_robot_errors=1, human_errors_in_fog=0.5)
    assert [g.name for g in maps] == ["D0", "D1", "D2"]
    assert all(isinstance(g, GridMap) and g.layout.n_rows == 5 for g in maps)


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"hole_density": 1.0}, "hole_density must be a number in [0, 1)"),
        ({"hole_density": -0.1}, "hole_density must be a number in [0, 1)"),
        ({"slippery_density": 1.0}, "slippery_density must be a number in [0, 1)"),
        ({"slippery_density": float("nan")}, "slippery_density"),
        ({"fog_fraction": 1.5}, "fog_fraction must be a number in [0, 1]"),
        ({"human_errors_in_fog": -1.0}, "human_errors_in_fog"),
        ({"false_negative_fraction": 2.0}, "false_negative_fraction"),
        ({"hole_density": 0.6, "slippery_density": 0.6}, "only 62 cells"),
        ({"n_human_errors": 40}, "40 human errors"),
        ({"n_robot_errors": 60}, "60 robot errors"),
        ({"n_human_errors": -1}, "n_human_errors must be an integer of at least 0"),
        ({"n_robot_errors": 1.5}, "n_robot_errors must be an integer"),
        ({"n_rows": 1}, "n_rows must be an integer of at least 2"),
        ({"n_cols": True}, "n_cols must be an integer"),
        ({"max_attempts": 0}, "max_attempts"),
        ({"start": (8, 0)}, "start (8, 0) is outside the 8x8 grid"),
        ({"goal": (0, 0)}, "start and goal are the same cell"),
        ({"fog_fraction": 0.0}, "6 of 7 human errors in fog do not fit in 0 fogged"),
        ({"fog_fraction": 1.0, "human_errors_in_fog": 0.0}, "0 clear cells"),
        ({"name": "bad name"}, "may only use letters"),
    ],
)
def test_bad_arguments_are_rejected(kwargs: dict[str, Any], fragment: str) -> None:
    with pytest.raises(DomainError) as info:
        generate_map(rng=random.Random(0), **kwargs)
    assert fragment in str(info.value)


@pytest.mark.parametrize(
    ("count", "kwargs", "fragment"),
    [
        (-1, {}, "count must be an integer of at least 0"),
        (2, {"rng": random.Random(0)}, "'rng'"),
        (2, {"name": "X"}, "'name'"),
    ],
)
def test_bad_set_arguments_are_rejected(count: int, kwargs: dict[str, Any], fragment: str) -> None:
    with pytest.raises(DomainError) as info:
        generate_map_set(count, seed=0, **kwargs)
    assert fragment in str(info.value)
