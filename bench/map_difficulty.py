"""Are generated maps as hard as the paper's? Per-map statistics of the paper's ten main-round
maps (MAP4..MAP13) against N maps from ``generate_map_set`` (default options).

Usage: python bench/map_difficulty.py [--count N] [--seed S] [--option KEY=VALUE ...]
                                      [--min-true-path L]

``--option`` passes a generator keyword (e.g. ``--option hole_density=0.2``) to try a setting.
``--min-true-path L`` instead draws maps one by one from ``generate_map`` (same options) and
keeps those whose true shortest path has at least L moves: what a rejection option of that
name in the generator would produce (the generator has no such option).
One line per statistic:

  stat=<name> paper_mean= paper_sd= paper_min= paper_max= gen_mean= gen_sd= gen_min= gen_max=
  paper_n= gen_n= mwu_p=<float> differs=yes|no                       (all on one line)

The test is a two-sided Mann-Whitney U (scipy.stats.mannwhitneyu, asymptotic with ties):
it asks whether one set's values tend to be larger, not whether the spreads differ (compare the
sd columns for that). ``differs=yes`` means p < 0.05; with this many statistics about one
such flag is expected by chance, so the last line gives the Bonferroni threshold too.

Definitions (paths count moves from start to goal; cells are 4-connected):
* true_path: holes and truly slippery cells avoided (``check_reachable``);
  true_shortest_paths: how many different paths have that length.
* hole_free_path: only holes avoided; slippery_detour = true_path - hole_free_path.
* human_belief_path / robot_belief_path: holes and the cells that agent would see as slippery
  (``human_perceived_slippery``, i.e. after observing every cell) avoided; a map where that
  agent believes the goal cut off counts 1 in human_cut_off / robot_cut_off and is left out
  of the statistics that need that path.
* slippery_on_hole_free_paths: truly slippery cells on at least one shortest hole-free path
  (the traps a planner that only knew the holes could walk into).
* slippery_on_human_path: truly slippery cells on at least one of the human's believed
  shortest paths (human false negatives the human would happily walk onto).
* human_errors_near_path: fraction of the human's error cells on, or 4-adjacent to, a cell of
  at least one of its believed shortest paths: the errors it meets, since an agent observes
  the four neighbours of the team's cell. human_errors_near_true_path: the same for the true
  shortest paths (defined on every map).
"""

from __future__ import annotations

import argparse
import math
import random
import statistics
from collections.abc import Callable, Sequence
from typing import Any

from scipy.stats import mannwhitneyu

from backend.domain import (
    UNREACHABLE,
    DistanceOracle,
    GridMap,
    Layout,
    check_reachable,
    generate_map,
    generate_map_set,
)
from backend.map_library import load_maps

PAPER_MAIN_MAPS = tuple(f"MAP{i}" for i in range(4, 14))
ALPHA = 0.05


def popcount(mask: int) -> int:
    return bin(mask).count("1")


class Routes:
    """Shortest start-to-goal paths of one map avoiding ``blocked`` cells."""

    def __init__(self, layout: Layout, blocked: int) -> None:
        # goal distances from the planner's oracle; start distances from the reversed layout
        reverse = Layout(name=layout.name, n_rows=layout.n_rows, n_cols=layout.n_cols,
                         start=layout.goal, goal=layout.start, holes=layout.holes)
        self.layout = layout
        self.to_goal = DistanceOracle(layout, max_entries=1).distances(blocked)
        self.from_start = DistanceOracle(reverse, max_entries=1).distances(blocked)
        self.length = self.to_goal[layout.start]

    @property
    def reachable(self) -> bool:
        return self.length < UNREACHABLE

    def on_some_path(self) -> int:
        """Bitmask of the cells on at least one shortest path (empty when unreachable)."""
        if not self.reachable:
            return 0
        return sum(1 << c for c in range(self.layout.size)
                   if self.from_start[c] + self.to_goal[c] == self.length)

    def count(self) -> int:
        """How many different shortest paths there are (0 when unreachable)."""
        if not self.reachable:
            return 0
        ways = [0] * self.layout.size
        ways[self.layout.start] = 1
        cells = sorted((c for c in range(self.layout.size)
                        if self.from_start[c] + self.to_goal[c] == self.length),
                       key=lambda c: self.from_start[c])
        for cell in cells[1:]:  # the start comes first (distance 0)
            ways[cell] = sum(ways[n] for n in self.layout.neighbours(cell)
                             if self.from_start[n] == self.from_start[cell] - 1)
        return ways[self.layout.goal]


def near(layout: Layout, cells: int) -> int:
    """``cells`` plus their 4-neighbours."""
    out = cells
    for cell in range(layout.size):
        if cells >> cell & 1:
            out |= layout.around[cell]
    return out


def map_stats(grid: GridMap) -> dict[str, float]:
    """Every statistic of one map; NaN where it is undefined (left out of that statistic)."""
    lay = grid.layout
    true = Routes(lay, lay.holes | grid.slippery)
    hole_free = Routes(lay, lay.holes)
    human = Routes(lay, lay.holes | grid.human_perceived_slippery)
    robot = Routes(lay, lay.holes | grid.robot_perceived_slippery)
    nan = math.nan

    def length(routes: Routes) -> float:
        return float(routes.length) if routes.reachable else nan

    human_path = human.on_some_path()
    n_human = popcount(grid.human_errors)
    return {
        "holes": popcount(lay.holes),
        "slippery": popcount(grid.slippery),
        "fog": popcount(lay.fog),
        "human_errors": n_human,
        "human_errors_in_fog": popcount(grid.human_errors & lay.fog),
        "human_false_negatives": popcount(grid.false_negatives(grid.human_errors)),
        "robot_errors": popcount(grid.robot_errors),
        "robot_false_negatives": popcount(grid.false_negatives(grid.robot_errors)),
        "true_path": length(true),
        "true_shortest_paths": true.count(),
        "hole_free_path": length(hole_free),
        "slippery_detour": length(true) - length(hole_free),
        "human_belief_path": length(human),
        "robot_belief_path": length(robot),
        "human_cut_off": int(not human.reachable),
        "robot_cut_off": int(not robot.reachable),
        "slippery_on_hole_free_paths": popcount(hole_free.on_some_path() & grid.slippery),
        "slippery_on_human_path": popcount(human_path & grid.slippery) if human.reachable
        else nan,
        "human_errors_near_path": (popcount(near(lay, human_path) & grid.human_errors) / n_human
                                   if human.reachable and n_human else nan),
        "human_errors_near_true_path": (
            popcount(near(lay, true.on_some_path()) & grid.human_errors) / n_human
            if n_human else nan),
    }


def describe(values: Sequence[float]) -> tuple[float, float, float, float]:
    sd = statistics.stdev(values) if len(values) > 1 else 0.0
    return statistics.fmean(values), sd, min(values), max(values)


def compare(name: str, paper: Sequence[float], generated: Sequence[float]) -> str:
    a = [v for v in paper if not math.isnan(v)]
    b = [v for v in generated if not math.isnan(v)]
    fields = [f"stat={name}"]
    for label, values in (("paper", a), ("gen", b)):
        if values:
            mean, sd, low, high = describe(values)
            fields.append(f"{label}_mean={mean:.2f} {label}_sd={sd:.2f} "
                          f"{label}_min={low:g} {label}_max={high:g}")
    fields.append(f"paper_n={len(a)} gen_n={len(b)}")
    if a and b:
        p = float(mannwhitneyu(a, b, alternative="two-sided").pvalue)
        fields.append(f"mwu_p={p:.4f} differs={'yes' if p < ALPHA else 'no'}")
    return " ".join(fields)


def parse_option(text: str) -> tuple[str, Any]:
    key, sep, raw = text.partition("=")
    if not sep:
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    value: Any
    if "," in raw:  # a pair, e.g. route_length=16,28
        return key.strip(), tuple(int(part) for part in raw.split(","))
    try:
        value = int(raw)
    except ValueError:
        try:
            value = float(raw)
        except ValueError:
            value = raw
    return key.strip(), value


def long_path_maps(count: int, seed: int, min_path: int,
                   options: dict[str, Any]) -> tuple[list[GridMap], int]:
    """``count`` distinct generated maps whose true shortest path is at least ``min_path``
    moves, and how many draws that took."""
    rng = random.Random(seed)
    maps: list[GridMap] = []
    seen: set[tuple[int, ...]] = set()
    draws = 0
    while len(maps) < count:
        grid = generate_map(rng=rng, name=f"GEN{len(maps)}", **options)
        draws += 1
        key = (grid.layout.holes, grid.layout.fog, grid.slippery, grid.human_errors,
               grid.robot_errors)
        if key not in seen and check_reachable(grid, grid.name) >= min_path:
            seen.add(key)
            maps.append(grid)
    return maps, draws


def run(count: int, seed: int, options: dict[str, Any], min_path: int = 0,
        emit: Callable[[str], None] = print) -> None:
    library = load_maps()
    paper = [map_stats(library[name]) for name in PAPER_MAIN_MAPS]
    shown = " ".join(f"{k}={v}" for k, v in options.items()) or "defaults"
    if min_path:
        grids, draws = long_path_maps(count, seed, min_path, options)
        shown += f" min_true_path={min_path} draws={draws}"
    else:
        grids = generate_map_set(count, seed=seed, **options)
    generated = [map_stats(g) for g in grids]
    emit(f"paper={','.join(PAPER_MAIN_MAPS)} generated={count} seed={seed} options={shown}")
    for name in paper[0]:
        emit(compare(name, [s[name] for s in paper], [s[name] for s in generated]))
    emit(f"test=mann_whitney_u two_sided alpha={ALPHA} "
         f"bonferroni_alpha={ALPHA / len(paper[0]):.4f} statistics={len(paper[0])}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--count", type=int, default=200, help="generated maps")
    parser.add_argument("--seed", type=int, default=2027, help="generate_map_set seed")
    parser.add_argument("--option", type=parse_option, action="append", default=[],
                        metavar="KEY=VALUE", help="a generate_map keyword (repeatable)")
    parser.add_argument("--min-true-path", type=int, default=0, metavar="L",
                        help="keep only generated maps whose true shortest path is >= L")
    args = parser.parse_args()
    run(args.count, args.seed, dict(args.option), args.min_true_path)


if __name__ == "__main__":
    main()
