"""Winding safe routes for generated maps, and the cells that keep the route the way to go.

The paper's maps are not random scatterings: their safe way from start to goal winds (22.6
moves on average against the 14 of a straight walk on 8x8), because slippery ice cuts off the
short ways that the holes leave open. Cells scattered uniformly almost never do that (a
14-move path in 19 of 20 draws), so the generator can first lay a route of a chosen length and
then put holes and slippery cells where they cut the shortcuts. All randomness comes from
``rng``.
"""

from __future__ import annotations

import random
from collections import deque
from collections.abc import Collection

from backend.domain.grid import Layout

MAX_EXPANSIONS = 20_000


def winding_route(rng: random.Random, lay: Layout, length: int) -> list[int] | None:
    """A path of cells from start to goal with ``length`` moves that touches itself nowhere
    (no two cells of it are neighbours unless consecutive, so no shortcut runs along it), or
    None when a bounded random depth-first search found none."""
    (r1, c1) = lay.coords(lay.goal)

    def distance(cell: int) -> int:
        r, c = lay.coords(cell)
        return abs(r1 - r) + abs(c1 - c)

    if length < distance(lay.start) or (length - distance(lay.start)) % 2:
        return None
    route, on_route = [lay.start], {lay.start}
    expansions = 0

    def extend() -> bool:
        nonlocal expansions
        expansions += 1
        here = route[-1]
        left = length - (len(route) - 1)
        if here == lay.goal:
            return left == 0
        if expansions > MAX_EXPANSIONS or distance(here) > left:
            return False
        options = lay.neighbours(here)
        rng.shuffle(options)
        for cell in options:
            if cell in on_route or any(n in on_route and n != here
                                       for n in lay.neighbours(cell)):
                continue
            route.append(cell)
            on_route.add(cell)
            if extend():
                return True
            route.pop()
            on_route.discard(cell)
        return False

    return route if extend() else None


def shortest_path(lay: Layout, blocked: Collection[int], rng: random.Random) -> list[int] | None:
    """One shortest path from start to goal avoiding ``blocked`` (ties broken at random)."""
    parent: dict[int, int] = {lay.start: lay.start}
    queue = deque([lay.start])
    while queue:
        cell = queue.popleft()
        if cell == lay.goal:
            path = [cell]
            while cell != lay.start:
                cell = parent[cell]
                path.append(cell)
            return path[::-1]
        neighbours = lay.neighbours(cell)
        rng.shuffle(neighbours)
        for n in neighbours:
            if n not in parent and n not in blocked:
                parent[n] = cell
                queue.append(n)
    return None


def cut_shortcuts(rng: random.Random, lay: Layout, route: list[int], holes: set[int],
                  count: int) -> set[int]:
    """Up to ``count`` cells off ``route`` that cut the paths shorter than it: each goes on a
    shortest path that avoids ``holes`` and the cells chosen so far, until the route is as
    short as any. The rest of the ``count`` is left to the caller."""
    on_route = set(route)
    cut: set[int] = set()
    while len(cut) < count:
        path = shortest_path(lay, holes | cut, rng)
        if path is None or len(path) >= len(route):
            break
        off = [c for c in path if c not in on_route]
        if not off:
            break
        cut.add(rng.choice(off))
    return cut
