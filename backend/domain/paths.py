"""Shortest paths under an agent's knowledge, cached by the set of cells that agent avoids.

A distance map (BFS from the goal over cells not in ``blocked``) answers every "how far is the
goal from here" and "which way is shortest" query for one knowledge state in O(1). Knowledge
changes rarely within a round, so a small per-map cache keyed by the ``blocked`` bitmask turns
the planner's thousands of path queries per decision into dictionary look-ups.
"""

from __future__ import annotations

import heapq
import random
from collections import deque

from backend.domain.grid import Direction, Layout

_DIRECTIONS = tuple(Direction)

UNREACHABLE = 1 << 30
"""Distance reported for cells from which the goal cannot be reached (or that are blocked)."""


class DistanceOracle:
    """Goal distances for one map, for any set of blocked cells. Not thread-safe by design:
    each planner/search owns its oracle (creating one is cheap)."""

    __slots__ = ("_best_cache", "_cache", "_goal", "_layout", "_max_entries", "_next_cache",
                 "_size", "_soft_cache", "_table")

    def __init__(self, layout: Layout, *, max_entries: int = 4096) -> None:
        self._layout = layout
        self._table = layout.step_table
        self._goal = layout.goal
        self._size = layout.size
        self._cache: dict[int, tuple[int, ...]] = {}
        self._next_cache: dict[int, tuple[int, ...]] = {}
        self._best_cache: dict[int, tuple[tuple[int, ...], ...]] = {}
        self._soft_cache: dict[tuple[int, int], tuple[int, ...]] = {}
        self._max_entries = max_entries

    def serves(self, layout: Layout) -> bool:
        """Whether this oracle answers for ``layout`` (same grid, goal and holes)."""
        return layout is self._layout or layout == self._layout

    def distances(self, blocked: int) -> tuple[int, ...]:
        """Moves from each cell to the goal avoiding ``blocked`` (the goal itself is never
        blocked). Blocked and cut-off cells get ``UNREACHABLE``."""
        blocked &= ~(1 << self._goal)
        found = self._cache.get(blocked)
        if found is None:
            if len(self._cache) >= self._max_entries:
                self._cache.clear()  # bounded memory; recomputing is cheap
            found = self._bfs(blocked)
            self._cache[blocked] = found
        return found

    def distances_crossing_fewest(self, blocked: int, soft: int) -> tuple[int, ...]:
        """Like ``distances``, but ``soft`` cells may be crossed at a price: each costs as much
        as a walk across the whole map, so the values lead along a way that crosses as few
        soft cells as possible and is the shortest of those. Each value is the way's cost from
        that cell counting the cell itself, so a best next cell is still the neighbour with
        the lowest value, one below the current cell's (which is never soft: the team stands
        on cells it has seen). Where ``soft`` is empty this equals ``distances(blocked)``."""
        blocked &= ~(1 << self._goal)
        soft &= ~(blocked | 1 << self._goal)
        key = (blocked, soft)
        found = self._soft_cache.get(key)
        if found is None:
            if len(self._soft_cache) >= self._max_entries:
                self._soft_cache.clear()
            found = self._dijkstra(blocked, soft)
            self._soft_cache[key] = found
        return found

    def _dijkstra(self, blocked: int, soft: int) -> tuple[int, ...]:
        price = self._size + 1
        dist = [UNREACHABLE] * self._size  # cost to the goal, not counting the cell itself
        dist[self._goal] = 0
        heap = [(0, self._goal)]
        table = self._table
        while heap:
            d, cell = heapq.heappop(heap)
            if d > dist[cell]:
                continue
            # entering ``cell`` from a neighbour costs a move, plus the price if it is soft
            nd = d + 1 + (price if soft >> cell & 1 else 0)
            for nxt in table[cell]:
                if nxt >= 0 and nd < dist[nxt] and not blocked >> nxt & 1:
                    dist[nxt] = nd
                    heapq.heappush(heap, (nd, nxt))
        return tuple(d + price if soft >> c & 1 and d < UNREACHABLE else d
                     for c, d in enumerate(dist))

    def _bfs(self, blocked: int) -> tuple[int, ...]:
        dist = [UNREACHABLE] * self._size
        dist[self._goal] = 0
        queue = deque([self._goal])
        table = self._table
        while queue:
            cell = queue.popleft()
            nd = dist[cell] + 1
            for nxt in table[cell]:
                if nxt >= 0 and dist[nxt] == UNREACHABLE and not blocked >> nxt & 1:
                    dist[nxt] = nd
                    queue.append(nxt)
        return tuple(dist)

    def next_table(self, blocked: int) -> tuple[int, ...]:
        """For each cell, the first shortest-path direction (Direction order) or -1 when the
        goal cannot be reached from it: the robot's take-control move in one look-up."""
        blocked &= ~(1 << self._goal)
        found = self._next_cache.get(blocked)
        if found is None:
            if len(self._next_cache) >= self._max_entries:
                self._next_cache.clear()
            found = tuple(self._first_best(cell, blocked) for cell in range(self._size))
            self._next_cache[blocked] = found
        return found

    def best_table(self, blocked: int) -> tuple[tuple[int, ...], ...]:
        """For each cell, every direction (as an int) that starts a shortest path; empty where
        the goal cannot be reached. Lets a simulated human pick a greedy move in one look-up."""
        blocked &= ~(1 << self._goal)
        found = self._best_cache.get(blocked)
        if found is None:
            if len(self._best_cache) >= self._max_entries:
                self._best_cache.clear()
            found = tuple(tuple(int(d) for d in self.best_directions(cell, blocked))
                          for cell in range(self._size))
            self._best_cache[blocked] = found
        return found

    def _first_best(self, cell: int, blocked: int) -> int:
        options = self.best_directions(cell, blocked)
        return int(options[0]) if options else -1

    def best_directions(self, cell: int, blocked: int) -> list[Direction]:
        """Directions from ``cell`` that start a shortest safe path (empty if none exists)."""
        dist = self.distances(blocked)
        row = self._table[cell]
        best = UNREACHABLE
        out: list[Direction] = []
        for index in range(4):
            nxt = row[index]
            if nxt < 0:
                continue
            d = dist[nxt]
            if d < best:
                best, out = d, [_DIRECTIONS[index]]
            elif d == best and d < UNREACHABLE:
                out.append(_DIRECTIONS[index])
        return out if best < UNREACHABLE else []

    def next_direction(
        self, cell: int, blocked: int, rng: random.Random | None = None
    ) -> Direction | None:
        """One shortest-path direction: the first in Direction order, or a random one of the
        tied best when ``rng`` is given. None when the goal is unreachable."""
        options = self.best_directions(cell, blocked)
        if not options:
            return None
        if rng is None or len(options) == 1:
            return options[0]
        return options[rng.randrange(len(options))]

    def path(self, cell: int, blocked: int) -> list[int]:
        """The deterministic shortest path from ``cell`` to the goal (inclusive of both ends),
        or [] when unreachable."""
        dist = self.distances(blocked)
        if dist[cell] >= UNREACHABLE:
            return []
        out = [cell]
        while cell != self._goal:
            direction = self.next_direction(cell, blocked)
            assert direction is not None  # finite distance guarantees a decreasing neighbour
            cell = self._table[cell][direction]
            out.append(cell)
        return out
