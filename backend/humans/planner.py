"""The simulated human's route finding: epsilon-greedy over shortest paths on its own knowledge.

Expertise psi is the paper's ``1 - epsilon``: with probability epsilon the human makes a random
move, otherwise it takes a shortest-path move on the map as it believes it to be (holes and the
cells it believes slippery are avoided). The paper's A* and this breadth-first distance map
give the same path lengths on a unit-cost grid; ties are broken at random so a population does
not all walk the same corridor.

What a random move may be is ``random_moves``:

* ``"safe"`` (the default): uniform among the legal moves that enter neither a hole nor a cell
  the human believes slippery, i.e. the cells the greedy branch avoids (with ``oracle_map`` set
  that is the true map's slippery cells, so both branches plan on the same knowledge). Only when
  every move is dangerous is it uniform among all of them. A person errs by taking a longer
  way, not by stepping into a hole they can see; the original's simulated human made no random
  moves at all (it chose between its own map's shortest path and the true one).
* ``"any"``: uniform among all legal moves, holes included: this module's earlier behaviour,
  kept so older runs can be reproduced (it draws exactly the same random numbers).
"""

from __future__ import annotations

import random
from collections.abc import Sequence

from backend.domain.actions import HumanAction
from backend.domain.grid import Direction, GridMap, Layout
from backend.domain.paths import UNREACHABLE, DistanceOracle
from backend.domain.views import HumanView


def legal_moves(view: HumanView) -> list[Direction]:
    return [a.direction for a in view.legal_actions if not a.is_detect]


def can_detect(view: HumanView, direction: Direction) -> bool:
    return HumanAction.detect(direction) in view.legal_actions


RANDOM_MOVES = ("safe", "any")
DEFAULT_RANDOM_MOVES = "safe"


def check_random_moves(value: object) -> str:
    if value not in RANDOM_MOVES:
        raise ValueError(f"random_moves must be 'safe' (avoid holes and cells believed "
                         f"slippery) or 'any' (every legal move), got {value!r}")
    return str(value)


class KnowledgePlanner:
    """Chooses move directions for one simulated human.

    ``oracle_map`` (opt-in) replaces the human's knowledge with the true slippery cells (in the
    greedy branch and in what a safe random move avoids): the original implementation did this
    for its greedy moves, no real participant can. ``random_moves`` is described above.
    """

    __slots__ = ("_layout", "_oracle", "epsilon", "oracle_map", "psi", "random_moves")

    def __init__(self, psi: float, oracle_map: GridMap | None = None, *,
                 random_moves: str = DEFAULT_RANDOM_MOVES) -> None:
        self.psi = psi
        self.epsilon = 1.0 - psi
        self.oracle_map = oracle_map
        self.random_moves = check_random_moves(random_moves)
        self._layout: Layout | None = None
        self._oracle: DistanceOracle | None = None

    def oracle(self, layout: Layout) -> DistanceOracle:
        """The distance oracle for ``layout``, rebuilt only when the map changes (its cache of
        BFS tables is what makes per-turn planning cheap)."""
        if self._oracle is None or (layout is not self._layout and layout != self._layout):
            if self.oracle_map is not None and self.oracle_map.layout != layout:
                raise ValueError(f"oracle_map {self.oracle_map.name!r} does not match the "
                                 f"layout being played ({layout.name!r})")
            self._layout = layout
            self._oracle = DistanceOracle(layout)
        return self._oracle

    def blocked(self, view: HumanView) -> int:
        """Cells the greedy branch avoids."""
        if self.oracle_map is not None:
            return view.layout.holes | self.oracle_map.slippery
        return view.layout.holes | view.believed_slippery

    def ranked(
        self, view: HumanView, rng: random.Random, options: Sequence[Direction]
    ) -> list[Direction]:
        """``options`` best first by distance to the goal on the human's knowledge; directions
        the knowledge cuts off are ranked by the holes-only distance after the reachable ones.
        Equal distances are shuffled, so ties are broken at random."""
        oracle = self.oracle(view.layout)
        own = oracle.distances(self.blocked(view))
        holes_only = oracle.distances(view.layout.holes)
        row = view.layout.step_table[view.pos]
        keyed = []
        for direction in options:
            nxt = row[direction]
            d_own, d_holes = own[nxt], holes_only[nxt]
            # reachable-by-knowledge first, then reachable avoiding holes, then the rest
            key = (0, d_own) if d_own < UNREACHABLE else (1, d_holes)
            keyed.append((key, rng.random(), direction))
        keyed.sort()
        return [direction for _, _, direction in keyed]

    def greedy(
        self, view: HumanView, rng: random.Random, exclude: Direction | None = None
    ) -> Direction:
        """A shortest-path move on the human's knowledge (random among ties). When its
        knowledge leaves no path, with ``random_moves="safe"`` it avoids holes and the cells
        it knows are slippery (it fell in or sensed them) and crosses as few of the cells it
        only believes slippery as it can (``random_moves="any"``, the earlier mover: it
        avoids only holes, and walks into a cell it fell into again and again); if even that
        fails, any allowed move. With safe moves it also never enters a hole while another
        move exists, even the excluded one: told to do something else where every other move
        is a hole, a person goes on with what they proposed rather than into the hole."""
        if self._goes_on(view, exclude):
            assert exclude is not None
            return exclude
        options = _allowed(view, exclude)
        if self.random_moves == "safe":
            options = _out_of_holes(view, options)
        oracle = self.oracle(view.layout)
        row = view.layout.step_table[view.pos]
        own = self.blocked(view)
        # the cut-off way is only worked out when the human's own map has no path
        ways = (oracle.distances(own) if i == 0 else self._cut_off(view, own) for i in range(2))
        for dist in ways:
            best = min(dist[row[d]] for d in options)
            if best < UNREACHABLE:
                tied = [d for d in options if dist[row[d]] == best]
                return tied[rng.randrange(len(tied))] if len(tied) > 1 else tied[0]
        return options[rng.randrange(len(options))]

    def move(
        self, view: HumanView, rng: random.Random, exclude: Direction | None = None
    ) -> Direction:
        """The epsilon-greedy move: a random move with probability 1 - psi, else greedy.
        ``exclude`` removes one direction (the opposing move when complying)."""
        if self._goes_on(view, exclude):
            assert exclude is not None
            return exclude
        if rng.random() < self.epsilon:
            options = _allowed(view, exclude)
            if self.random_moves == "safe":
                # still one uniform pick from rng, only among fewer options
                options = self.safe(view, options) or _out_of_holes(view, options)
            return options[rng.randrange(len(options))]
        return self.greedy(view, rng, exclude)

    def _cut_off(self, view: HumanView, own: int) -> tuple[int, ...]:
        """The way where its knowledge leaves none (see ``greedy``)."""
        oracle, holes = self.oracle(view.layout), view.layout.holes
        if self.random_moves != "safe":
            return oracle.distances(holes)
        known = holes | (view.revealed & own)
        return oracle.distances_crossing_fewest(known, own & ~known)

    def _goes_on(self, view: HumanView, exclude: Direction | None) -> bool:
        """With safe moves, whether a human told to do something other than ``exclude`` goes
        on with it: every other move enters a hole or a cell it believes slippery (one it
        fell into, say) and ``exclude`` enters neither. No one complies into a known danger."""
        if exclude is None or self.random_moves != "safe":
            return False
        moves = legal_moves(view)
        if exclude not in moves:
            return False
        blocked, row = self.blocked(view), view.layout.step_table[view.pos]
        return (not blocked >> row[exclude] & 1
                and all(blocked >> row[d] & 1 for d in moves if d != exclude))

    def safe(self, view: HumanView, options: Sequence[Direction]) -> list[Direction]:
        """The ``options`` that enter no cell the greedy branch avoids."""
        if self.oracle_map is not None:
            self.oracle(view.layout)  # raises if oracle_map is another map's truth
        blocked = self.blocked(view)
        row = view.layout.step_table[view.pos]
        return [d for d in options if not blocked >> row[d] & 1]


def _out_of_holes(view: HumanView, options: list[Direction]) -> list[Direction]:
    """``options`` without the moves into holes; if only holes are left, the legal moves that
    enter none (the excluded one included); if there are none, ``options``."""
    holes, row = view.layout.holes, view.layout.step_table[view.pos]
    kept = [d for d in options if not holes >> row[d] & 1]
    return kept or [d for d in legal_moves(view) if not holes >> row[d] & 1] or options


def _allowed(view: HumanView, exclude: Direction | None) -> list[Direction]:
    moves = legal_moves(view)
    if not moves:
        raise ValueError("the human has no legal move: the round is over")
    allowed = [d for d in moves if d != exclude]
    # every cell of a valid grid has at least two neighbours, so this only guards misuse
    return allowed or moves
