"""Counterbalancing: the orders in which a participant meets the conditions.

A *cell* is one condition order. The assignment code gives each participant a cell index and
balances how many participants each cell has; this module only says what the cells are.

* ``latin_square``: a Williams design. Every condition appears once in every position and the
  design is balanced for first-order carry-over: for an even number of conditions, n rows in
  which each ordered pair of adjacent conditions occurs exactly once; for an odd number, the
  n rows plus their mirror images (2n rows), in which each ordered pair occurs exactly twice.
* ``full_permutation``: all n! orders, in lexicographic order of the declared order.
* ``random``: one cell; every participant gets a fresh seeded shuffle.

Pure: randomness comes in as a ``random.Random``; nothing here does I/O. The map order of a
participant is ``study.map_order`` (it needs the whole study).
"""

from __future__ import annotations

import itertools
import random
from collections.abc import Sequence
from typing import Literal, get_args

from backend.study.errors import ConfigError

CounterbalanceScheme = Literal["latin_square", "full_permutation", "random"]
SCHEMES: tuple[str, ...] = get_args(CounterbalanceScheme)

MAX_FULL_PERMUTATION_CONDITIONS = 8
"""Above this, n! cells (40320 for 8) can never all be filled; use ``latin_square`` instead."""


def condition_orders(scheme: str, condition_ids: Sequence[str]) -> list[tuple[str, ...]]:
    """The counterbalance cells for ``condition_ids`` under ``scheme``."""
    ids = tuple(condition_ids)
    if not ids:
        raise ConfigError("counterbalancing needs at least one condition")
    if len(set(ids)) != len(ids):
        raise ConfigError(f"condition ids must be unique, got {list(ids)}")
    if scheme == "latin_square":
        return [tuple(ids[i] for i in row) for row in williams_rows(len(ids))]
    if scheme == "full_permutation":
        if len(ids) > MAX_FULL_PERMUTATION_CONDITIONS:
            raise ConfigError(f"full_permutation supports at most "
                              f"{MAX_FULL_PERMUTATION_CONDITIONS} conditions, got {len(ids)}")
        return list(itertools.permutations(ids))
    if scheme == "random":
        return [ids]
    raise ConfigError(f"unknown counterbalance scheme {scheme!r}; use one of {', '.join(SCHEMES)}")


def williams_rows(n: int) -> list[tuple[int, ...]]:
    """Williams design over ``0..n-1``: n rows for even n, 2n rows for odd n (one for n=1)."""
    if n < 1:
        raise ConfigError("a Williams design needs at least one condition")
    if n == 1:
        return [(0,)]  # one condition has one order; its mirror would be a duplicate cell
    # First row 0, 1, n-1, 2, n-2, ...: the differences between neighbours then run through
    # every non-zero residue once, so shifting the row by r = 0..n-1 gives each ordered pair
    # of neighbours exactly once when n is even.
    first = [0]
    low, high = 1, n - 1
    while len(first) < n:
        first.append(low)
        low += 1
        if len(first) < n:
            first.append(high)
            high -= 1
    rows = [tuple((c + shift) % n for c in first) for shift in range(n)]
    if n % 2:
        # For odd n one square repeats some pairs and misses others; its mirror image
        # supplies exactly the missing ones, so the two together cover each pair twice.
        rows += [row[::-1] for row in rows]
    return rows


def order_for(scheme: str, cells: Sequence[tuple[str, ...]], cell_index: int,
              rng: random.Random) -> tuple[str, ...]:
    """The condition order of the participant in cell ``cell_index``.

    For ``random`` the single cell is shuffled with ``rng`` (seed it per participant to make
    the order reproducible). An index outside the cells means the study's conditions changed
    after participants were assigned, which is a configuration problem.
    """
    if not 0 <= cell_index < len(cells):
        raise ConfigError(f"counterbalance cell {cell_index} does not exist (the design has "
                          f"{len(cells)} cells); were the study's conditions changed?")
    cell = tuple(cells[cell_index])
    if scheme == "random":
        return tuple(rng.sample(cell, len(cell)))
    if scheme not in SCHEMES:
        raise ConfigError(f"unknown counterbalance scheme {scheme!r}")
    return cell
