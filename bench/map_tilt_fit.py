"""Experiment (issue 27, not shipped): the independent-cell prior tilted toward the study maps'
detours, sampled by MCMC. Usage: python bench/map_tilt_fit.py [--maps paper|study] [--rounds N]
[--draws N]; it prints each fitting round's mean detour and pattern frequencies against the
maps'. Finding so far: single-cell Metropolis steps mix too slowly toward walled worlds (after 6
rounds lam 1.9 moves the mean detour from 0.2 to 2.1 moves, against 7.2 on the paper's maps),
so the planner does not use it yet; a sampler that proposes whole walls (as the generator
builds them) is the next step.

Study maps are built around a winding safe route: walls of holes and slippery ice cut the short
ways off (the paper's maps need 7 more moves than the holes alone would, on average; the study
generator 6), and both agents' errors sit on the route so that their own views often show no
way. Independent cells at the maps' rates almost never draw such a world: 80 % of their truths
need no detour at all, and a steering robot's walk from the start is half as long in them as in
the real maps. A planner searching those worlds expects an easy round and exploits it.

``MapTilt`` is the exponential family closest to the independent prior (least relative entropy)
that reproduces two statistics of the maps: the true detour (safe path length minus the
holes-only one) through ``lam``, and the four view patterns (``worlds.PATTERNS``) through
``pattern_log_weights``:

    p(world | layout, knowledge)  ∝  independent(world | knowledge) · exp(lam · detour + β[pattern])

``TiltedSampler`` draws from it by Metropolis-Hastings: each step redraws one cell from its
independent posterior (truth and both readings, as ``WorldSampler`` draws them), so the
prior's factors cancel and a step is accepted with the tilt's ratio (and only if the goal stays
reachable). The parameters are fitted to maps by ``fit_tilt`` (``bench/calibration.py`` prints
the fit).
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

from backend.domain.grid import GridMap, Layout
from backend.domain.paths import UNREACHABLE, DistanceOracle
from backend.planning.worlds import MapPrior, RobotKnowledge, WorldSampler

DETOUR_CAP = 20  # detours beyond this many moves count as this many (a bounded statistic)


@dataclass(frozen=True)
class MapTilt:
    lam: float  # weight of one move of true detour
    pattern_log_weights: tuple[float, float, float, float]  # β per view pattern
    steps_per_cell: float = 3.0  # MCMC steps per free cell before a world is used

    def __post_init__(self) -> None:
        if not (math.isfinite(self.lam) and all(math.isfinite(b)
                                                for b in self.pattern_log_weights)):
            raise ValueError("a map tilt's parameters must be finite numbers")
        if len(self.pattern_log_weights) != 4:
            raise ValueError("pattern_log_weights needs one number per view pattern (4)")
        if not self.steps_per_cell > 0:
            raise ValueError("steps_per_cell must be positive")


class TiltedSampler(WorldSampler):
    """``WorldSampler`` with the tilt: an independent draw, then MCMC steps."""

    def __init__(self, layout: Layout, prior: MapPrior, oracle: DistanceOracle,
                 tilt: MapTilt, *, max_tries: int = 400) -> None:
        super().__init__(layout, prior.independent(), oracle, max_tries=max_tries)
        self.tilt = tilt
        self._holes_only = oracle.distances(layout.holes)[layout.start]
        self.accepted = self.proposed = 0

    def statistics(self, grid: GridMap) -> tuple[int, int]:
        """(detour, view pattern) of a complete world (detours capped at ``DETOUR_CAP``)."""
        return self._stats(grid.slippery, grid.robot_errors, grid.human_errors)

    def _stats(self, slippery: int, robot_errors: int, human_errors: int) -> tuple[int, int]:
        lay, distances = self.layout, self.oracle.distances
        safe = distances(lay.holes | slippery)[lay.start]
        detour = DETOUR_CAP if safe >= UNREACHABLE else min(DETOUR_CAP,
                                                             safe - self._holes_only)
        robot = distances(lay.holes | (slippery ^ robot_errors))[lay.start]
        human = distances(lay.holes | (slippery ^ human_errors))[lay.start]
        return detour, 2 * (robot >= UNREACHABLE) + (human >= UNREACHABLE)

    def _log_tilt(self, stats: tuple[int, int]) -> float:
        return self.tilt.lam * stats[0] + self.tilt.pattern_log_weights[stats[1]]

    def sample(self, known: RobotKnowledge, rng: random.Random) -> GridMap:
        grid = super().sample(known, rng)  # independent and reachable
        if not self._reachable(grid):
            return grid
        return self.walk(grid, known, rng, round(self.tilt.steps_per_cell * len(self._ice)))

    def walk(self, grid: GridMap, known: RobotKnowledge, rng: random.Random,
             steps: int) -> GridMap:
        """``steps`` Metropolis-Hastings steps from ``grid`` (which must agree with ``known``
        and have a reachable goal)."""
        cells = self._ice
        lay = self.layout
        distances = self.oracle.distances
        log_t = self._log_tilt(self.statistics(grid))
        slippery, r_err, h_err = grid.slippery, grid.robot_errors, grid.human_errors
        for _ in range(steps):
            cell = cells[int(rng.random() * len(cells))]
            bit = 1 << cell
            slip, robot_wrong, human_wrong = self._draw_cell(cell, known, rng)
            new_s = (slippery & ~bit) | (bit if slip else 0)
            new_r = (r_err & ~bit) | (bit if robot_wrong else 0)
            new_h = (h_err & ~bit) | (bit if human_wrong else 0)
            if new_s == slippery and new_r == r_err and new_h == h_err:
                continue
            self.proposed += 1
            if new_s != slippery and distances(lay.holes | new_s)[lay.start] >= UNREACHABLE:
                continue  # the truth must leave the goal reachable
            new_log = self._log_tilt(self._stats(new_s, new_r, new_h))
            if new_log >= log_t or rng.random() < math.exp(new_log - log_t):
                slippery, r_err, h_err, log_t = new_s, new_r, new_h, new_log
                self.accepted += 1
        return GridMap(layout=self.layout, slippery=slippery, human_errors=h_err,
                       robot_errors=r_err)


def fit_tilt(maps: list[GridMap], prior: MapPrior, *, rounds: int = 6, draws: int = 30,
             seed: int = 0) -> tuple[MapTilt, list[str]]:
    """Fit ``lam`` and the pattern weights so that worlds drawn on the maps' own layouts (with
    nothing known) show the maps' mean detour and pattern frequencies: a few rounds of
    moment matching (each a stochastic gradient step of the exponential family's likelihood).
    Returns the tilt and one log line per round."""
    rng = random.Random(seed)
    oracles = {grid.layout.name: DistanceOracle(grid.layout) for grid in maps}
    target_detour = 0.0
    target_patterns = [1.0] * 4  # one pseudo-count each, as derive_prior
    for grid in maps:
        lay = grid.layout
        sampler = TiltedSampler(lay, prior, oracles[lay.name], MapTilt(0.0, (0.0,) * 4))
        detour, pattern = sampler.statistics(grid)
        target_detour += detour / len(maps)
        target_patterns[pattern] += 1
    total = sum(target_patterns)
    target_freq = [c / total for c in target_patterns]
    tilt = MapTilt(0.0, (0.0,) * 4)
    log: list[str] = []
    nothing = RobotKnowledge(seen=0, revealed=0, believed_slippery=0)
    for step in range(rounds):
        detours, counts = 0.0, [0.5] * 4
        n = 0
        for grid in maps:
            sampler = TiltedSampler(grid.layout, prior, oracles[grid.layout.name], tilt)
            for _ in range(draws):
                world = sampler.sample(nothing, rng)
                d, p = sampler.statistics(world)
                detours += d
                counts[p] += 1
                n += 1
        mean_detour = detours / n
        freq = [c / sum(counts) for c in counts]
        log.append(f"round={step} lam={tilt.lam:.3f} mean_detour={mean_detour:.2f} "
                   f"target={target_detour:.2f} patterns="
                   f"{','.join(f'{f:.3f}' for f in freq)} target="
                   f"{','.join(f'{f:.3f}' for f in target_freq)}")
        # a detour's spread under the current tilt is a few moves: a step of the mean gap
        # over a variance of about 16 is a damped Newton step
        lam = tilt.lam + (target_detour - mean_detour) / 16.0
        betas = tuple(b + math.log(t / f) for b, t, f in
                      zip(tilt.pattern_log_weights, target_freq, freq, strict=True))
        shift = betas[0]
        tilt = MapTilt(lam, tuple(b - shift for b in betas))  # type: ignore[arg-type]
    return tilt, log


def main() -> None:
    import argparse

    from backend.domain import generate_map_set
    from backend.map_library import load_maps
    from backend.planning.worlds import derive_prior
    from backend.study.definitions.sections import GeneratedMapsConfig

    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--maps", choices=("paper", "study"), default="paper")
    parser.add_argument("--rounds", type=int, default=6)
    parser.add_argument("--draws", type=int, default=20)
    args = parser.parse_args()
    if args.maps == "paper":
        library = load_maps()
        maps = [library[f"MAP{i}"] for i in range(1, 14)]
        prior = MapPrior()
    else:
        maps = generate_map_set(60, seed=99, **GeneratedMapsConfig().generator_options())
        prior = derive_prior(maps)
    tilt, log = fit_tilt(maps, prior, rounds=args.rounds, draws=args.draws)
    print("\n".join(log))
    print(tilt)


if __name__ == "__main__":
    main()
