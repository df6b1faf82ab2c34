"""What the participant could see before each turn, and the public layout of each round's map.

The knowledge before turn k is the board the server sent the participant with the reply to
turn k-1 (stored with every step, ``Step.response["board"]``); before the first turn it is the
board of the round's initial state. Both come from ``game.board_state``, the participant's side
of the board: the public layout, the ice they know slippery or safe and the ice that looks
slippery to them. The true slippery cells and the robot's beliefs are never read here.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

from backend.domain.errors import MapError
from backend.domain.grid import Direction, GridMap, cells_of
from backend.domain.rules import Game
from backend.study.data.cells import joined
from backend.study.decisions.engine import grid_for
from backend.study.definitions.stored import round_params
from backend.study.participation.game import board_state

DIRECTIONS = {d.name.lower(): d for d in Direction}
EMPTY: dict[str, Any] = {"target_cell": None, "target_known_as": None,
                         "known_slippery_before": None, "known_safe_before": None,
                         "looks_slippery_before": None}


@dataclass(frozen=True)
class Board:
    """The participant's board at one moment (cells as integers)."""

    rows: int
    cols: int
    start: int
    goal: int
    holes: frozenset[int]
    known_slippery: frozenset[int]
    known_safe: frozenset[int]
    looks_slippery: frozenset[int]

    @classmethod
    def from_reply(cls, board: Any) -> Board | None:
        """The board of a stored reply (``None`` when the reply carries none)."""
        if not isinstance(board, Mapping):
            return None
        try:
            known = frozenset(int(c) for c in board.get("known_slippery") or ())
            safe = {int(c) for c in (*(board.get("visited") or ()),
                                     *(board.get("checked_safe") or ()))}
            believed = frozenset(int(c) for c in board.get("believed_slippery") or ())
            return cls(rows=int(board["rows"]), cols=int(board["cols"]),
                       start=int(board["start"]), goal=int(board["goal"]),
                       holes=frozenset(int(c) for c in board.get("holes") or ()),
                       known_slippery=known, known_safe=frozenset(safe),
                       looks_slippery=believed - known)
        except (KeyError, TypeError, ValueError):
            return None

    def target(self, pos: int, direction: Direction) -> int | None:
        row, col = divmod(pos, self.cols)
        d_row, d_col = direction.delta
        row, col = row + d_row, col + d_col
        if not (0 <= row < self.rows and 0 <= col < self.cols):
            return None
        return row * self.cols + col

    def known_as(self, cell: int | None) -> str:
        if cell is None:
            return "off_map"
        if cell == self.goal:
            return "goal"
        if cell in self.holes:
            return "hole"
        if cell in self.known_slippery:
            return "known_slippery"
        if cell in self.known_safe:
            return "known_safe"
        if cell in self.looks_slippery:
            return "looks_slippery"
        return "unknown"


@lru_cache(maxsize=256)
def _grid(map_name: str, map_text: str | None) -> GridMap | None:
    try:
        return grid_for(map_name, map_text)
    except (KeyError, MapError):  # a map no longer in the library
        return None


def layout_columns(map_name: str, map_text: str | None = None) -> dict[str, Any]:
    """A round's map for rounds.csv: its public layout and its hidden cells (empty if the map
    is gone: a round stored before maps were kept, whose library file was removed)."""
    grid = _grid(map_name, map_text)
    if grid is None:
        return dict.fromkeys(LAYOUT_COLUMNS)
    layout = grid.layout
    return {"map_rows": layout.n_rows, "map_cols": layout.n_cols,
            "start_cell": layout.start, "goal_cell": layout.goal,
            "hole_cells": joined(cells_of(layout.holes)),
            "fog_cells": joined(cells_of(layout.fog)),
            "slippery_cells": joined(cells_of(grid.slippery)),
            "human_error_cells": joined(cells_of(grid.human_errors)),
            "robot_error_cells": joined(cells_of(grid.robot_errors))}


LAYOUT_COLUMNS = ("map_rows", "map_cols", "start_cell", "goal_cell", "hole_cells", "fog_cells",
                  "slippery_cells", "human_error_cells", "robot_error_cells")


def initial_board(map_name: str, map_text: str | None,
                  rules: Mapping[str, Any]) -> Board | None:
    """The participant's board before the first turn of a round."""
    grid = _grid(map_name, map_text)
    if grid is None:
        return None
    game = Game(grid, round_params(rules))
    return Board.from_reply(board_state(game, game.initial_state()))


def _cells(cells: Iterable[int]) -> str:
    return ";".join(str(c) for c in sorted(cells))


def knowledge_columns(board: Board | None, pos_before: int, human_action: str
                      ) -> dict[str, Any]:
    """The steps.csv columns on what the participant knew before a turn."""
    if board is None:
        return dict(EMPTY)
    direction = DIRECTIONS.get(human_action.rpartition("_")[2])
    target = board.target(pos_before, direction) if direction is not None else None
    return {"target_cell": target,
            "target_known_as": board.known_as(target) if direction is not None else None,
            "known_slippery_before": _cells(board.known_slippery),
            "known_safe_before": _cells(board.known_safe),
            "looks_slippery_before": _cells(board.looks_slippery)}


class BoardsBefore:
    """Follows steps given round by round, in turn order: ``before`` gives the board the
    participant saw before a step, then remembers the board the step's reply showed."""

    def __init__(self) -> None:
        self._round: int | None = None
        self._board: Board | None = None

    def before(self, round_id: int, map_name: str, map_text: str | None,
               rules: Mapping[str, Any], reply: Any) -> Board | None:
        if round_id != self._round:
            self._round = round_id
            self._board = initial_board(map_name, map_text, rules)
        seen = self._board
        self._board = Board.from_reply(reply.get("board") if isinstance(reply, Mapping)
                                       else None)
        return seen
