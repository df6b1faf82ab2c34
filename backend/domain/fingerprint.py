"""What a participant can see of a map before the first move, as a comparable key.

The board shows the grid's size, start, goal and holes from the start. A map whose key equals
the key of a published map (in any of the grid's mirror images and rotations, which keep the
look of the lake) can be looked up, and with it the slippery cells the map file lists. The
study server uses this to warn when a study recruiting real participants plays such maps.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator

from backend.domain.grid import GridMap, cells_of

VisibleKey = tuple[int, int, int, int, frozenset[int]]
"""(rows, columns, start cell, goal cell, hole cells)."""


def visible_key(grid: GridMap) -> VisibleKey:
    lay = grid.layout
    return (lay.n_rows, lay.n_cols, lay.start, lay.goal, frozenset(cells_of(lay.holes)))


def visible_keys(grid: GridMap) -> set[VisibleKey]:
    """The keys of ``grid`` and of each of its symmetric images (8 for a square grid, 4
    otherwise)."""
    lay = grid.layout
    return {_apply(lay.n_rows, lay.n_cols, lay.start, lay.goal, lay.holes, move, shape)
            for move, shape in _symmetries(lay.n_rows, lay.n_cols)}


Move = Callable[[int, int], tuple[int, int]]


def _symmetries(n: int, m: int) -> Iterator[tuple[Move, tuple[int, int]]]:
    yield (lambda r, c: (r, c)), (n, m)
    yield (lambda r, c: (r, m - 1 - c)), (n, m)
    yield (lambda r, c: (n - 1 - r, c)), (n, m)
    yield (lambda r, c: (n - 1 - r, m - 1 - c)), (n, m)
    # the transposes turn an n x m grid into an m x n one
    yield (lambda r, c: (c, r)), (m, n)
    yield (lambda r, c: (c, n - 1 - r)), (m, n)
    yield (lambda r, c: (m - 1 - c, r)), (m, n)
    yield (lambda r, c: (m - 1 - c, n - 1 - r)), (m, n)


def _apply(n: int, m: int, start: int, goal: int, holes: int, move: Move,
           shape: tuple[int, int]) -> VisibleKey:
    rows, cols = shape

    def cell(index: int) -> int:
        r, c = move(*divmod(index, m))
        return r * cols + c

    return (rows, cols, cell(start), cell(goal), frozenset(cell(h) for h in cells_of(holes)))
