"""Seeded random Frozen-Lake maps whose goal is reachable on the true map.

The defaults mimic the paper's 8x8 maps: about 9 holes and 9 slippery cells, 40% of the cells
in one fog blob, 7 human-error cells (6 of them in fog) and 5 robot-error cells, about half of
each agent's errors false negatives (truly slippery cells it sees as safe). Densities and
fractions count the cells other than start and goal, rounded half up. All randomness comes from
the ``rng`` argument, so a seed fixes the result.
"""

from __future__ import annotations

import dataclasses
import math
import random
from collections.abc import Collection
from dataclasses import dataclass
from typing import Any

from backend.domain.errors import DomainError, MapError
from backend.domain.grid import GridMap, Layout, mask_of
from backend.domain.mapfile import check_map_name, check_reachable
from backend.domain.routes import cut_shortcuts, shortest_path, winding_route

DEFAULT_MAX_ATTEMPTS = 1000


@dataclass(frozen=True)
class _Plan:
    """How many cells of each kind one map gets (fixed before any attempt)."""

    holes: int
    slippery: int
    fog: int
    human: int
    human_fog: int
    human_fn: int
    robot: int
    robot_fn: int


def generate_map(
    *,
    rng: random.Random,
    n_rows: int = 8,
    n_cols: int = 8,
    hole_density: float = 0.15,
    slippery_density: float = 0.14,
    fog_fraction: float = 0.4,
    n_human_errors: int = 7,
    n_robot_errors: int = 5,
    human_errors_in_fog: float = 6 / 7,
    false_negative_fraction: float = 0.5,
    start: tuple[int, int] | None = None,
    goal: tuple[int, int] | None = None,
    route_length: tuple[int, int] | None = None,
    name: str = "GENERATED",
    notes: str | None = None,
    max_attempts: int = DEFAULT_MAX_ATTEMPTS,
) -> GridMap:
    """Draw a random map (start top-left and goal bottom-right unless given as (row, col)).

    ``route_length`` (lowest, highest moves): first lay a winding safe route of a length drawn
    from that range, put the holes off it and the slippery cells first where they cut the ways
    shorter than the route (``backend.domain.routes``), as in the paper's maps; None scatters
    holes and slippery cells uniformly (short, open maps).

    Raises DomainError for arguments no map can satisfy and MapError when ``max_attempts``
    draws all left the goal unreachable."""
    check_map_name(name, "generate_map")
    for label, count in (("n_rows", n_rows), ("n_cols", n_cols)):
        _check_int(label, count, minimum=2)
    _check_int("max_attempts", max_attempts, minimum=1)
    start_rc = start if start is not None else (0, 0)
    goal_rc = goal if goal is not None else (n_rows - 1, n_cols - 1)
    base = _base_layout(name, n_rows, n_cols, start_rc, goal_rc)
    plan = _make_plan(
        free=base.size - 2, hole_density=hole_density, slippery_density=slippery_density,
        fog_fraction=fog_fraction, n_human_errors=n_human_errors,
        n_robot_errors=n_robot_errors, human_errors_in_fog=human_errors_in_fog,
        false_negative_fraction=false_negative_fraction,
    )
    if notes is None:
        notes = (
            f"Generated {n_rows}x{n_cols} map: {plan.holes} holes, {plan.slippery} slippery, "
            f"{plan.fog} fog cells, {plan.human} human errors ({plan.human_fog} in fog), "
            f"{plan.robot} robot errors."
        )
    lengths = _route_lengths(base, route_length)
    unreachable = 0
    for _ in range(max_attempts):
        grid = _attempt(rng, base, plan, notes, lengths)
        if grid is None:
            continue
        try:
            check_reachable(grid, name)
        except MapError:
            unreachable += 1  # redraw: the rules need a safe path to the goal
            continue
        return grid
    if unreachable == 0:
        raise MapError(
            f"in {max_attempts} attempts no layout had room for {plan.human_fog} of "
            f"{plan.human} human errors in fog with {plan.human_fn} of them slippery; change "
            "human_errors_in_fog, false_negative_fraction or fog_fraction",
            source=name,
        )
    raise MapError(
        f"no map with a reachable goal in {max_attempts} attempts: holes ({plan.holes}) and "
        f"slippery cells ({plan.slippery}) block every path; lower hole_density or "
        "slippery_density",
        source=name,
    )


def generate_map_set(
    count: int, *, seed: int | str, name_prefix: str = "GEN", **kwargs: Any
) -> list[GridMap]:
    """``count`` distinct maps named ``name_prefix + index`` (0-based), all drawn from one
    ``random.Random(seed)``; ``kwargs`` go to ``generate_map``."""
    _check_int("count", count, minimum=0)
    for reserved in ("rng", "name"):
        if reserved in kwargs:
            raise DomainError(
                f"generate_map_set sets {reserved!r} itself (from seed and name_prefix)"
            )
    rng = random.Random(seed)
    maps: list[GridMap] = []
    seen: set[tuple[int, ...]] = set()
    limit = 20 * count + 100
    for _ in range(limit):
        if len(maps) == count:
            return maps
        grid = generate_map(rng=rng, name=f"{name_prefix}{len(maps)}", **kwargs)
        key = _content(grid)
        if key in seen:
            continue
        seen.add(key)
        if "notes" not in kwargs:
            grid = dataclasses.replace(grid, notes=f"{grid.notes} Set seed {seed!r}.")
        maps.append(grid)
    if len(maps) == count:
        return maps
    raise MapError(
        f"found only {len(maps)} distinct maps of {count} in {limit} draws: these settings "
        "allow too few different maps",
        source=name_prefix,
    )


# --- argument checks ---------------------------------------------------------------------


def _check_int(label: str, value: int, *, minimum: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise DomainError(f"{label} must be an integer of at least {minimum}, got {value!r}")


def _check_fraction(label: str, value: float, *, closed: bool) -> None:
    upper_ok = value <= 1 if closed else value < 1
    if isinstance(value, bool) or not isinstance(value, int | float) or not (
        math.isfinite(value) and value >= 0 and upper_ok
    ):
        interval = "[0, 1]" if closed else "[0, 1)"
        raise DomainError(f"{label} must be a number in {interval}, got {value!r}")


def _share(fraction: float, total: int) -> int:
    return math.floor(fraction * total + 0.5)  # half up: 0.5 of 5 is 3, not Python's 2


def _base_layout(
    name: str, n_rows: int, n_cols: int, start: tuple[int, int], goal: tuple[int, int]
) -> Layout:
    for label, (row, col) in (("start", start), ("goal", goal)):
        if not (0 <= row < n_rows and 0 <= col < n_cols):
            raise DomainError(f"{label} {(row, col)} is outside the {n_rows}x{n_cols} grid")
    if start == goal:
        raise DomainError(f"start and goal are the same cell {start}")
    return Layout(name=name, n_rows=n_rows, n_cols=n_cols, start=start[0] * n_cols + start[1],
                  goal=goal[0] * n_cols + goal[1], holes=0)


def _make_plan(
    *, free: int, hole_density: float, slippery_density: float, fog_fraction: float,
    n_human_errors: int, n_robot_errors: int, human_errors_in_fog: float,
    false_negative_fraction: float,
) -> _Plan:
    _check_fraction("hole_density", hole_density, closed=False)
    _check_fraction("slippery_density", slippery_density, closed=False)
    _check_fraction("fog_fraction", fog_fraction, closed=True)
    _check_fraction("human_errors_in_fog", human_errors_in_fog, closed=True)
    _check_fraction("false_negative_fraction", false_negative_fraction, closed=True)
    _check_int("n_human_errors", n_human_errors, minimum=0)
    _check_int("n_robot_errors", n_robot_errors, minimum=0)
    holes, slippery = _share(hole_density, free), _share(slippery_density, free)
    fog = _share(fog_fraction, free)
    if holes + slippery > free:
        raise DomainError(
            f"hole_density and slippery_density ask for {holes} holes and {slippery} slippery "
            f"cells but only {free} cells besides start and goal exist"
        )
    ice = free - holes - slippery
    plan = _Plan(
        holes=holes, slippery=slippery, fog=fog, human=n_human_errors,
        human_fog=_share(human_errors_in_fog, n_human_errors),
        human_fn=_share(false_negative_fraction, n_human_errors),
        robot=n_robot_errors, robot_fn=_share(false_negative_fraction, n_robot_errors),
    )
    for who, total, fn in (("human", plan.human, plan.human_fn),
                           ("robot", plan.robot, plan.robot_fn)):
        if fn > slippery or total - fn > ice:
            raise DomainError(
                f"{total} {who} errors ({fn} false negatives on slippery cells, {total - fn} "
                f"false positives on ice) do not fit in {slippery} slippery and {ice} ice "
                f"cells; ask for fewer {who} errors or fewer holes"
            )
    if plan.human_fog > fog or plan.human - plan.human_fog > free - fog:
        raise DomainError(
            f"{plan.human_fog} of {plan.human} human errors in fog do not fit in {fog} fogged "
            f"and {free - fog} clear cells; change fog_fraction or human_errors_in_fog"
        )
    return plan


# --- drawing -----------------------------------------------------------------------------


def _route_lengths(base: Layout, route_length: tuple[int, int] | None) -> list[int] | None:
    """The route lengths a draw may pick (those of the start-goal parity), checked once."""
    if route_length is None:
        return None
    low, high = route_length
    _check_int("route_length's lowest", low, minimum=1)
    _check_int("route_length's highest", high, minimum=low)
    (r0, c0), (r1, c1) = base.coords(base.start), base.coords(base.goal)
    manhattan = abs(r1 - r0) + abs(c1 - c0)
    lengths = [n for n in range(max(low, manhattan), high + 1) if (n - manhattan) % 2 == 0]
    if not lengths or lengths[-1] > base.size - 1:
        raise DomainError(f"route_length {route_length} has no length from {manhattan} "
                          f"(start to goal) to {base.size - 1} moves of the right parity "
                          f"(the distance plus an even number)")
    return lengths


def _attempt(rng: random.Random, base: Layout, plan: _Plan, notes: str,
             lengths: list[int] | None = None) -> GridMap | None:
    """One draw; None when the human errors' fog split cannot be met on this layout (or no
    route of the drawn length was found)."""
    free = [c for c in range(base.size) if c not in (base.start, base.goal)]
    fog = _fog_blob(rng, base, free, plan.fog)
    if lengths is None:
        holes = set(rng.sample(free, plan.holes))
        open_cells = [c for c in free if c not in holes]
        slippery = set(rng.sample(open_cells, plan.slippery))
    else:
        route = winding_route(rng, base, rng.choice(lengths))
        if route is None or len(free) - (len(route) - 2) < plan.holes + plan.slippery:
            return None
        off_route = [c for c in free if c not in set(route)]
        # walls across the short ways, holes and slippery ice mixed (slippery first, as in
        # the paper's maps, where holes alone never cut the straight ways off)
        walls = sorted(cut_shortcuts(rng, base, route, set(), plan.holes + plan.slippery))
        rng.shuffle(walls)
        slippery = set(walls[:plan.slippery])
        holes = set(walls[plan.slippery:])
        rest = [c for c in off_route if c not in holes and c not in slippery]
        extra = rng.sample(rest, plan.holes + plan.slippery - len(walls))
        slippery |= set(extra[:plan.slippery - len(slippery)])
        holes |= set(extra[len(extra) - (plan.holes - len(holes)):]) if plan.holes > len(holes) \
            else set()
        safe_way = shortest_path(base, holes | slippery, rng)
        if safe_way is None or len(safe_way) - 1 < lengths[0]:
            return None  # the cells ran out before every short way was cut: draw again
        open_cells = [c for c in free if c not in holes]
    slip_cells = [c for c in open_cells if c in slippery]
    ice_cells = [c for c in open_cells if c not in slippery]
    human = _pick_errors(rng, slip_cells, ice_cells, plan.human_fn, plan.human - plan.human_fn,
                         fog=fog, in_fog=plan.human_fog)
    if human is None:
        return None
    robot = rng.sample(slip_cells, plan.robot_fn) + rng.sample(ice_cells,
                                                               plan.robot - plan.robot_fn)
    if lengths is not None:
        # neither agent knows the way (the paper: "neither the robot nor the human is aware of
        # this path"): each sees two cells of the route as slippery, where its errors allow
        assert route is not None
        on_route = [c for c in route[1:-1] if c not in slippery]
        # and where one is wrong the other is usually right, as in the paper's maps (0.7
        # error cells shared), so that together they can find the way
        for needed in (1, 2):
            human = _one_on_route(rng, human, ice_cells, on_route, fog, at_least=needed,
                                  avoid=set(robot))
            robot = _one_on_route(rng, robot, ice_cells, on_route, 0, at_least=needed,
                                  avoid=set(human))
        # and its false negatives rather not open a short way through slippery ice that it
        # would then believe safe (the paper's robot sees no way at all on 8 of 10 maps)
        human = _cut_off_view(rng, base, holes, slippery, human, fog, tries=CUT_OFF_TRIES,
                              avoid=set(robot))
        robot = _cut_off_view(rng, base, holes, slippery, robot, 0, tries=CUT_OFF_TRIES,
                              avoid=set(human))
    return GridMap(layout=dataclasses.replace(base, holes=mask_of(holes), fog=fog),
                   slippery=mask_of(slippery), human_errors=mask_of(human),
                   robot_errors=mask_of(robot), notes=notes)


CUT_OFF_TRIES = 6


def _cut_off_view(rng: random.Random, base: Layout, holes: set[int], slippery: set[int],
                  errors: list[int], fog: int, *, tries: int,
                  avoid: Collection[int] = ()) -> list[int]:
    """``errors`` with its false negatives (slippery seen as safe) moved, up to ``tries``
    times, to other slippery cells of the same fog state until the agent's view shows no way
    to the goal; as drawn when no such move was found."""
    def view_open(chosen: list[int]) -> bool:
        seen = (slippery ^ set(chosen)) | holes
        return shortest_path(base, seen, rng) is not None

    current = list(errors)
    for _ in range(tries):
        if not view_open(current):
            return current
        false_negatives = [c for c in current if c in slippery]
        if not false_negatives:
            break
        old = rng.choice(false_negatives)
        others = [c for c in slippery if c not in current and c not in avoid
                  and (fog >> c & 1) == (fog >> old & 1)]
        if not others:
            break
        new = rng.choice(others)
        current = [new if c == old else c for c in current]
    return current if not view_open(current) else errors


def _one_on_route(rng: random.Random, errors: list[int], ice_cells: list[int],
                  on_route: list[int], fog: int, at_least: int = 1,
                  avoid: Collection[int] = ()) -> list[int]:
    """``errors`` with one more of its false positives (ice seen as slippery) moved onto the
    route, keeping whether it is fogged (the fog split stays as planned); unchanged when
    ``at_least`` are there already or no swap fits."""
    ice = set(ice_cells)
    if sum(c in ice for c in errors if c in on_route) >= at_least:
        return errors
    swaps = [(old, new) for old in errors if old in ice and old not in on_route for new in on_route
             if new not in errors and new not in avoid and (fog >> old & 1) == (fog >> new & 1)]
    if not swaps:
        return errors
    old, new = rng.choice(swaps)
    return [new if c == old else c for c in errors]


def _fog_blob(rng: random.Random, base: Layout, free: list[int], count: int) -> int:
    """Grow fog from a random seed cell through random frontier cells: the paper's fog forms
    patches, not salt-and-pepper. Start and goal stay clear."""
    allowed = set(free)
    fog: set[int] = set()
    frontier: list[int] = []
    while len(fog) < count:
        if not frontier:  # a new patch (the first, or where the free cells are cut apart)
            frontier.append(rng.choice([c for c in free if c not in fog]))
        cell = frontier.pop(rng.randrange(len(frontier)))
        if cell in fog:
            continue
        fog.add(cell)
        frontier += [n for n in base.neighbours(cell) if n in allowed and n not in fog]
    return mask_of(fog)


def _pick_errors(
    rng: random.Random, slip_cells: list[int], ice_cells: list[int], n_fn: int, n_fp: int,
    *, fog: int, in_fog: int,
) -> list[int] | None:
    """``n_fn`` slippery and ``n_fp`` ice cells, exactly ``in_fog`` of them fogged."""
    pools = [[c for c in cells if (fog >> c & 1) == want]
             for cells in (slip_cells, ice_cells) for want in (1, 0)]
    slip_fog, slip_clear, ice_fog, ice_clear = pools
    # a = false negatives in fog; the rest of the fog quota falls on false positives
    options = [
        a for a in range(n_fn + 1)
        if a <= len(slip_fog) and n_fn - a <= len(slip_clear)
        and 0 <= in_fog - a <= min(n_fp, len(ice_fog)) and n_fp - (in_fog - a) <= len(ice_clear)
    ]
    if not options:
        return None
    a = rng.choice(options)
    b = in_fog - a
    return (rng.sample(slip_fog, a) + rng.sample(slip_clear, n_fn - a)
            + rng.sample(ice_fog, b) + rng.sample(ice_clear, n_fp - b))


def _content(grid: GridMap) -> tuple[int, ...]:
    lay = grid.layout
    return (lay.n_rows, lay.n_cols, lay.start, lay.goal, lay.holes, lay.fog, grid.slippery,
            grid.human_errors, grid.robot_errors)
