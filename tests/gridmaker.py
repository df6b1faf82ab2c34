"""Shared test helpers: small maps written as rows of symbols."""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from backend.domain.grid import GridMap, mask_of


def make_grid(
    terrain: Sequence[str],
    *,
    fog: Sequence[str] | None = None,
    human_errors: Iterable[tuple[int, int]] = (),
    robot_errors: Iterable[tuple[int, int]] = (),
    name: str = "test",
) -> GridMap:
    """Build a GridMap from rows of B/G/H/S/F (fog rows: F fog, anything else clear)."""
    n_rows, n_cols = len(terrain), len(terrain[0])

    def where(rows: Sequence[str], symbol: str) -> list[int]:
        return [r * n_cols + c for r, row in enumerate(rows) for c, ch in enumerate(row)
                if ch == symbol]

    (start,) = where(terrain, "B")
    (goal,) = where(terrain, "G")
    return GridMap.build(
        name=name,
        n_rows=n_rows,
        n_cols=n_cols,
        start=start,
        goal=goal,
        holes=mask_of(where(terrain, "H")),
        slippery=mask_of(where(terrain, "S")),
        fog=mask_of(where(fog, "F")) if fog else 0,
        human_errors=mask_of(r * n_cols + c for r, c in human_errors),
        robot_errors=mask_of(r * n_cols + c for r, c in robot_errors),
    )
