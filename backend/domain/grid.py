"""The static description of a Frozen-Lake map.

``Layout`` is everything both agents may see from the start: size, start, goal, holes and fog.
``GridMap`` adds the hidden truth (which cells are slippery) and each agent's perception errors.
Views handed to the human and the robot carry only the ``Layout``, so a model cannot peek at the
truth by accident.

Cells are integers ``row * n_cols + col`` (row 0 is the top). Sets of cells are Python ints used
as bitmasks, so knowledge states are tiny, immutable and hashable: the planner copies and compares
them millions of times.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from enum import IntEnum

from backend.domain.errors import MapError


class Direction(IntEnum):
    UP = 0
    RIGHT = 1
    DOWN = 2
    LEFT = 3

    @property
    def delta(self) -> tuple[int, int]:
        return _DELTAS[self]

    @property
    def opposite(self) -> Direction:
        return Direction((self + 2) % 4)

    @property
    def label(self) -> str:
        return self.name.lower()


_DELTAS = ((-1, 0), (0, 1), (1, 0), (0, -1))


def mask_of(cells: Iterable[int]) -> int:
    mask = 0
    for cell in cells:
        mask |= 1 << cell
    return mask


def cells_of(mask: int) -> Iterator[int]:
    """Yield the cell indices set in ``mask`` in increasing order."""
    while mask:
        low = mask & -mask
        yield low.bit_length() - 1
        mask ^= low


@dataclass(frozen=True)
class Layout:
    """The public part of a map. ``holes`` and ``fog`` are bitmasks."""

    name: str
    n_rows: int
    n_cols: int
    start: int
    goal: int
    holes: int
    fog: int = 0
    # for each cell, the cell one step away in each Direction (-1 off the grid)
    step_table: tuple[tuple[int, int, int, int], ...] = field(
        init=False, repr=False, compare=False
    )
    # for each cell, the bitmask of its in-grid 4-neighbours (what an agent observes there)
    around: tuple[int, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.n_rows < 2 or self.n_cols < 2:
            raise MapError("a map needs at least 2 rows and 2 columns", source=self.name)
        for label, cell in (("start", self.start), ("goal", self.goal)):
            if not 0 <= cell < self.size:
                raise MapError(f"the {label} cell is outside the grid", source=self.name)
        if self.start == self.goal:
            raise MapError("start and goal are the same cell", source=self.name)
        for label, mask in (("holes", self.holes), ("fog", self.fog)):
            self.check_mask(label, mask)
        if self.holes & ((1 << self.start) | (1 << self.goal)):
            raise MapError("start and goal cannot be holes", source=self.name)
        table = _build_step_table(self.n_rows, self.n_cols)
        object.__setattr__(self, "step_table", table)
        around = tuple(mask_of(n for n in row if n >= 0) for row in table)
        object.__setattr__(self, "around", around)

    def check_mask(self, label: str, mask: int) -> None:
        if mask < 0 or mask >> self.size:
            raise MapError(f"{label} include a cell outside the grid", source=self.name)

    @property
    def size(self) -> int:
        return self.n_rows * self.n_cols

    def cell(self, row: int, col: int) -> int:
        if not (0 <= row < self.n_rows and 0 <= col < self.n_cols):
            raise MapError(f"cell ({row}, {col}) is outside the grid", source=self.name)
        return row * self.n_cols + col

    def coords(self, cell: int) -> tuple[int, int]:
        return divmod(cell, self.n_cols)

    def neighbour(self, cell: int, direction: Direction) -> int:
        """The cell one step away, or -1 when that step leaves the grid."""
        return self.step_table[cell][direction]

    def neighbours(self, cell: int) -> list[int]:
        return [n for n in self.step_table[cell] if n >= 0]

    def direction_between(self, a: int, b: int) -> Direction | None:
        for direction in Direction:
            if self.step_table[a][direction] == b:
                return direction
        return None

    def is_hole(self, cell: int) -> bool:
        return bool(self.holes >> cell & 1)


@dataclass(frozen=True)
class GridMap:
    """A map with its hidden truth. ``slippery`` and the error sets are bitmasks.

    ``human_errors``/``robot_errors`` are cells that agent perceives wrongly: a truly slippery
    error cell looks safe to it (false negative), a truly safe one looks slippery (false positive).
    """

    layout: Layout
    slippery: int
    human_errors: int = 0
    robot_errors: int = 0
    notes: str = ""

    def __post_init__(self) -> None:
        lay = self.layout
        for label, mask in (
            ("slippery cells", self.slippery),
            ("human errors", self.human_errors),
            ("robot errors", self.robot_errors),
        ):
            lay.check_mask(label, mask)
        if lay.holes & self.slippery:
            raise MapError("a cell cannot be both a hole and slippery", source=lay.name)
        ends = (1 << lay.start) | (1 << lay.goal)
        if self.slippery & ends:
            raise MapError("start and goal must be safe ice", source=lay.name)
        if (self.human_errors | self.robot_errors) & (lay.holes | ends):
            raise MapError(
                "error cells must be ice or slippery cells: holes, start and goal are seen "
                "correctly by everyone",
                source=lay.name,
            )

    @classmethod
    def build(
        cls,
        *,
        name: str,
        n_rows: int,
        n_cols: int,
        start: int,
        goal: int,
        holes: int,
        slippery: int,
        fog: int = 0,
        human_errors: int = 0,
        robot_errors: int = 0,
        notes: str = "",
    ) -> GridMap:
        layout = Layout(name=name, n_rows=n_rows, n_cols=n_cols, start=start, goal=goal,
                        holes=holes, fog=fog)
        return cls(layout=layout, slippery=slippery, human_errors=human_errors,
                   robot_errors=robot_errors, notes=notes)

    @property
    def name(self) -> str:
        return self.layout.name

    @property
    def human_perceived_slippery(self) -> int:
        """Cells the human sees as slippery when it observes them (truth XOR its errors)."""
        return self.slippery ^ self.human_errors

    @property
    def robot_perceived_slippery(self) -> int:
        return self.slippery ^ self.robot_errors

    def is_slippery(self, cell: int) -> bool:
        return bool(self.slippery >> cell & 1)

    def false_negatives(self, errors: int) -> int:
        return errors & self.slippery

    def false_positives(self, errors: int) -> int:
        return errors & ~self.slippery


def _build_step_table(n_rows: int, n_cols: int) -> tuple[tuple[int, int, int, int], ...]:
    table = []
    for cell in range(n_rows * n_cols):
        row, col = divmod(cell, n_cols)
        entry = []
        for dr, dc in _DELTAS:
            r, c = row + dr, col + dc
            entry.append(r * n_cols + c if 0 <= r < n_rows and 0 <= c < n_cols else -1)
        table.append((entry[0], entry[1], entry[2], entry[3]))
    return tuple(table)
