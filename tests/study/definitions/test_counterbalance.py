"""Counterbalancing: the Williams property by counting, permutations, seeded random orders, maps."""

from __future__ import annotations

import math
import random
from collections import Counter

import pytest

from backend.study.definitions import STUDY_CONFIG_DIR, StudyConfig, load_study
from backend.study.definitions.counterbalance import (
    MAX_FULL_PERMUTATION_CONDITIONS,
    condition_orders,
    order_for,
)
from backend.study.definitions.sections import GeneratedMapsConfig
from backend.study.definitions.study import map_order
from backend.study.errors import ConfigError

# deliberately not in sorted order, so a design over indices must be mapped back correctly
IDS = ("take_control", "no_assist", "interrupt", "explain", "adv", "pomcp")


def _check_williams(n: int) -> None:
    ids = IDS[:n]
    cells = condition_orders("latin_square", ids)
    assert len(cells) == (n if n % 2 == 0 else 2 * n)
    assert all(sorted(cell) == sorted(ids) for cell in cells), "every cell is an order of all"
    assert len(set(cells)) == len(cells), "no cell repeats"
    per_position = len(cells) // n
    for position in range(n):
        counts = Counter(cell[position] for cell in cells)
        assert counts == dict.fromkeys(ids, per_position), f"position {position}: {counts}"
    pairs = Counter((cell[i], cell[i + 1]) for cell in cells for i in range(n - 1))
    expected = 1 if n % 2 == 0 else 2
    all_pairs = [(a, b) for a in ids for b in ids if a != b]
    assert {pair: pairs[pair] for pair in all_pairs} == dict.fromkeys(all_pairs, expected)
    assert sum(pairs.values()) == len(all_pairs) * expected  # and nothing else


@pytest.mark.parametrize("n", [2, 3, 4, 5, 6])
def test_latin_square_is_a_williams_design(n: int) -> None:
    _check_williams(n)


def test_williams_check_rejects_a_plain_cyclic_square() -> None:
    # the cyclic Latin square is balanced per position but not for carry-over: the counting
    # above must notice, or it would prove nothing
    ids = IDS[:4]
    cyclic = [tuple(ids[(i + s) % 4] for i in range(4)) for s in range(4)]
    pairs = Counter((c[i], c[i + 1]) for c in cyclic for i in range(3))
    assert max(pairs.values()) > 1


def test_one_condition_has_one_order() -> None:
    assert condition_orders("latin_square", ["only"]) == [("only",)]
    assert condition_orders("full_permutation", ["only"]) == [("only",)]


def test_full_permutation_lists_all_orders_lexicographically_in_declared_order() -> None:
    assert condition_orders("full_permutation", ["b", "a", "c"]) == [
        ("b", "a", "c"), ("b", "c", "a"), ("a", "b", "c"),
        ("a", "c", "b"), ("c", "b", "a"), ("c", "a", "b")]
    for n in range(1, 6):
        cells = condition_orders("full_permutation", IDS[:n])
        assert len(cells) == math.factorial(n) == len(set(cells))


def test_full_permutation_refuses_too_many_conditions() -> None:
    ids = [f"c{i}" for i in range(MAX_FULL_PERMUTATION_CONDITIONS + 1)]
    with pytest.raises(ConfigError, match="at most"):
        condition_orders("full_permutation", ids)


def test_random_is_one_cell_shuffled_reproducibly_per_seed() -> None:
    cells = condition_orders("random", IDS[:5])
    assert cells == [IDS[:5]]
    orders = [order_for("random", cells, 0, random.Random(seed)) for seed in range(30)]
    assert all(sorted(o) == sorted(IDS[:5]) for o in orders)
    assert orders == [order_for("random", cells, 0, random.Random(seed)) for seed in range(30)]
    assert len(set(orders)) > 5, "different seeds give different orders"


def test_order_for_fixed_schemes_returns_the_cell_and_ignores_the_rng() -> None:
    cells = condition_orders("latin_square", IDS[:3])
    for index, cell in enumerate(cells):
        assert order_for("latin_square", cells, index, random.Random(index)) == cell


@pytest.mark.parametrize("index", [-1, 6, 100])
def test_order_for_refuses_a_cell_that_does_not_exist(index: int) -> None:
    cells = condition_orders("latin_square", IDS[:3])
    with pytest.raises(ConfigError, match="does not exist"):
        order_for("latin_square", cells, index, random.Random(0))


@pytest.mark.parametrize("ids", [[], ["a", "a"]])
def test_condition_orders_refuses_empty_or_repeated_ids(ids: list[str]) -> None:
    with pytest.raises(ConfigError):
        condition_orders("latin_square", ids)


def test_unknown_scheme_is_refused() -> None:
    with pytest.raises(ConfigError, match="unknown counterbalance scheme"):
        condition_orders("balanced", ["a", "b"])
    with pytest.raises(ConfigError, match="unknown counterbalance scheme"):
        order_for("balanced", [("a", "b")], 0, random.Random(0))


# --- maps ------------------------------------------------------------------------------------
PAPER_MAIN_MAPS = tuple(f"MAP{i}" for i in range(4, 14))


@pytest.fixture(scope="module")
def data_collection() -> StudyConfig:
    """The data-collection study on the paper's written pool of ten maps (the shipped file
    generates its maps instead; the pool logic is what these tests are about)."""
    shipped = load_study(STUDY_CONFIG_DIR / "data_collection.yaml")
    return with_maps(shipped, pool=PAPER_MAIN_MAPS, generate=None, assignment="random")


def with_maps(config: StudyConfig, **changes: object) -> StudyConfig:
    # model_copy skips validation, which lets the guard in map_order itself be tested
    return config.model_copy(update={"maps": config.maps.model_copy(update=changes)})


def test_fixed_assignment_takes_the_pool_in_order(data_collection: StudyConfig) -> None:
    config = with_maps(data_collection, assignment="fixed")
    assert map_order(config, random.Random(1)) == list(config.maps.pool)[:10]


def test_random_assignment_is_a_seeded_shuffle(data_collection: StudyConfig) -> None:
    assert data_collection.maps.assignment == "random"
    orders = [map_order(data_collection, random.Random(seed)) for seed in range(10)]
    for order in orders:
        assert len(order) == data_collection.main_round_count == 10
        assert sorted(order) == sorted(data_collection.maps.pool), "each map once"
    assert orders == [map_order(data_collection, random.Random(seed)) for seed in range(10)]
    assert len({tuple(o) for o in orders}) > 1


def test_a_larger_pool_gives_distinct_maps_for_every_round(data_collection: StudyConfig) -> None:
    config = with_maps(data_collection, pool=(*data_collection.maps.pool, "MAP1", "MAP2"))
    for seed in range(5):
        order = map_order(config, random.Random(seed))
        assert len(order) == 10 == len(set(order))
        assert set(order) <= set(config.maps.pool)


def test_a_short_pool_repeats_only_with_allow_reuse(data_collection: StudyConfig) -> None:
    short = ("MAP4", "MAP5", "MAP6")
    fixed = with_maps(data_collection, pool=short, assignment="fixed", allow_reuse=True)
    assert map_order(fixed, random.Random(0)) == [*short, *short, *short, "MAP4"]
    shuffled = with_maps(data_collection, pool=short, allow_reuse=True)
    order = map_order(shuffled, random.Random(3))
    assert len(order) == 10
    assert all(sorted(order[i:i + 3]) == sorted(short) for i in (0, 3, 6)), "whole passes"
    with pytest.raises(ConfigError, match="allow_reuse"):
        map_order(with_maps(data_collection, pool=short, allow_reuse=False), random.Random(0))



def test_maps_generated_per_participant_are_named_after_them(
        data_collection: StudyConfig) -> None:
    shipped = load_study(STUDY_CONFIG_DIR / "data_collection.yaml")
    order = map_order(shipped, random.Random(0), owner="0123456789abcdef")
    assert order == [f"01234567-{k}" for k in range(1, 11)]


def test_a_generated_study_pool_is_assigned_like_a_written_one(
        data_collection: StudyConfig) -> None:
    generate = GeneratedMapsConfig(per="study", pool_size=12)
    config = with_maps(data_collection, pool=(), generate=generate, assignment="random")
    orders = [map_order(config, random.Random(seed)) for seed in range(5)]
    for order in orders:
        assert len(order) == 10 == len(set(order))
        assert set(order) <= {f"gen-{k}" for k in range(1, 13)}
    assert len({tuple(o) for o in orders}) > 1
