"""How far the goal is for a steering robot: the walk behind the team model's leaf values.

The robot steers along its shortest path on its own beliefs (as its take-control moves do),
reading the cells around it as it goes and rerouting when a reading changes its beliefs; a fall
restarts the walk at the start and teaches it the cell. Two ways to value that walk:

* ``exact`` in one world (the true map, or the robot's beliefs taken as the truth): falls
  happen exactly where that world is slippery;
* ``expected`` over the robot's belief about the map (``MapPrior``): the path on today's
  beliefs, each cell charged its posterior chance of being a fall the robot cannot see coming
  (slippery but read as safe) and of a reading that forces a detour. It depends only on what
  the robot knows, not on a sampled world, so every particle at a leaf gets the same value
  and the search's estimates do not carry the sampled worlds' spread. (Falls inside the tree
  still happen in the sampled worlds.)

Both return (moves, falls): moves is infinite when no way is left.
"""

from __future__ import annotations

import math

from backend.domain.paths import UNREACHABLE, DistanceOracle
from backend.domain.rules import Game, WorldState
from backend.planning.worlds import MapPrior

DETOUR_MOVES = 2.0  # a cell read as slippery on the path costs about one step around it


class RobotWalker:
    """Cached walks for one search (the caches are keyed by what the robot knows)."""

    def __init__(self, oracle: DistanceOracle, prior: MapPrior | None = None) -> None:
        self.oracle = oracle
        self.prior = prior
        self._cache: dict[tuple[int, ...], tuple[float, float]] = {}
        if prior is not None:
            r = prior.robot
            self._fall_seen = prior.p_slippery(False)  # read as safe, yet slippery
            self._fall_read_slippery = prior.p_slippery(True)
            self._fall_unseen = prior.slippery_rate * r.false_negative
            self._read_slippery = (prior.slippery_rate * (1 - r.false_negative)
                                   + (1 - prior.slippery_rate) * r.false_positive)

    def walk(self, game: Game, world: WorldState) -> tuple[float, float]:
        if self.prior is None:
            key: tuple[int, ...] = (id(game), world.robot_seen, world.revealed, world.pos)
        else:  # the expectation depends on the robot's knowledge only
            key = (world.robot_seen, world.revealed, world.pos, game.robot_believed(world))
        found = self._cache.get(key)
        if found is None:
            found = self.exact(game, world) if self.prior is None else self.expected(game, world)
            if len(self._cache) > 50_000:
                self._cache.clear()
            self._cache[key] = found
        return found

    def exact(self, game: Game, world: WorldState) -> tuple[float, float]:
        lay = game.layout
        holes, table, around, goal, start = lay.holes, lay.step_table, lay.around, lay.goal, \
            lay.start
        slippery, readings = game.grid.slippery, game.grid.robot_perceived_slippery
        distances = self.oracle.distances
        known = game.robot_believed(world)
        fallen = world.revealed & slippery  # what the robot's move never enters
        seen = world.robot_seen
        cell, moves, falls = world.pos, 0, 0
        dist = distances(holes | known)
        while moves < 4 * lay.size and falls < 8:
            new = around[cell] & ~seen
            if new:
                seen |= new
                if readings & new:
                    known |= readings & new
                    dist = distances(holes | known)
            if dist[cell] >= UNREACHABLE:  # the robot's own move falls back to this
                dist = self._cut_off(game, holes | fallen, known & ~fallen)
                if dist[cell] >= UNREACHABLE:
                    break
            nxt = _downhill(table[cell], dist)
            moves += 1
            if slippery >> nxt & 1:
                falls += 1
                known |= 1 << nxt
                fallen |= 1 << nxt
                dist = distances(holes | known)
                cell = start
            elif nxt == goal:
                return float(moves), float(falls)
            else:
                cell = nxt
                if known >> nxt & 1:  # walking on a cell shows it safe
                    known &= ~(1 << nxt)
                    dist = distances(holes | known)
        return math.inf, 0.0

    def expected(self, game: Game, world: WorldState) -> tuple[float, float]:
        lay = game.layout
        holes, table, goal = lay.holes, lay.step_table, lay.goal
        believed = game.robot_believed(world)
        revealed, seen = world.revealed, world.robot_seen
        dist = self.oracle.distances(holes | believed)
        if dist[world.pos] >= UNREACHABLE:  # the robot's move avoids only what it knows
            dist = self._cut_off(game, holes | (revealed & believed), believed & ~revealed)
            if dist[world.pos] >= UNREACHABLE:
                return math.inf, 0.0
        path = _path(table, dist, world.pos, goal)
        total = len(path)
        restart = len(_path(table, dist, lay.start, goal)) if lay.start != world.pos else total
        moves, falls = float(total), 0.0
        for step, cell in enumerate(path, start=1):
            bit = 1 << cell
            if cell == goal or revealed & bit:
                continue
            if seen & bit:
                q = self._fall_read_slippery if believed & bit else self._fall_seen
            else:
                q = self._fall_unseen
                moves += self._read_slippery * DETOUR_MOVES
            # a fall here: ``step`` moves spent, then the way from the start instead of the rest
            moves += q * (step + restart - (total - step))
            falls += q
        return moves, falls

    def _cut_off(self, game: Game, blocked: int, believed: int) -> tuple[int, ...]:
        """The robot's way where it believes the goal cut off (``Game.robot_distances``)."""
        if game.params.cut_off_crosses_fewest:
            return self.oracle.distances_crossing_fewest(blocked, believed)
        return self.oracle.distances(blocked)


def _path(table: tuple[tuple[int, int, int, int], ...], dist: tuple[int, ...], cell: int,
          goal: int) -> list[int]:
    """The cells a walk downhill on ``dist`` enters from ``cell`` to the goal."""
    out: list[int] = []
    while cell != goal and len(out) < len(dist):
        cell = _downhill(table[cell], dist)
        if cell < 0:
            break
        out.append(cell)
    return out


def _downhill(row: tuple[int, int, int, int], dist: tuple[int, ...]) -> int:
    """The neighbour closest to the goal (the first in Direction order on ties)."""
    best, chosen = UNREACHABLE, -1
    for nxt in row:
        if nxt >= 0 and dist[nxt] < best:
            best, chosen = dist[nxt], nxt
    return chosen
