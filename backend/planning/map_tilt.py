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


# Fitted by ``fit_tilt`` (10 rounds; docs/simulation-results.md, "Issue 27"): on the paper's
# MAP1..MAP13 (mean detour 7.23 moves; the sampler draws 6.4-7.0) and on 60 maps of the study
# generator's defaults, seed 99, with their own rates (``worlds.STUDY_PRIOR``; detour 7.93,
# drawn 7.6-7.7). Pattern weights are noisy to about 0.2 (156 and 180 draws per round).
PAPER_TILT = MapTilt(lam=1.0, pattern_log_weights=(0.0, 0.01, 0.86, 1.61), steps_per_cell=20.0)
STUDY_TILT = MapTilt(lam=1.43, pattern_log_weights=(0.0, -0.08, 2.08, 2.63),
                     steps_per_cell=20.0)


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
        grid = self.belief_start(known, rng)
        return self.walk(grid, known, rng, round(self.tilt.steps_per_cell * len(self._ice)))

    def belief_start(self, known: RobotKnowledge, rng: random.Random) -> GridMap:
        """A chain's first world: the robot's readings taken as the truth where it has read
        (unseen cells and every human reading drawn from the prior), opened along the way
        that crosses the fewest cells it reads as slippery if they leave the goal cut off
        (those readings become its false alarms). It carries the walls the robot sees, which
        a chain from an independent draw would take very long to build."""
        lay = self.layout
        grid = self._draw(known, rng)
        read = known.seen & ~known.revealed
        slippery = (grid.slippery & ~read) | (known.believed_slippery & read)
        robot_errors = grid.robot_errors & ~read
        hard = lay.holes | (known.revealed & known.believed_slippery)
        if self.oracle.distances(hard | slippery)[lay.start] >= UNREACHABLE:
            dist = self.oracle.distances_crossing_fewest(hard, slippery & ~hard)
            cell = lay.start
            while cell != lay.goal and dist[cell] < UNREACHABLE:
                nxt = min((c for c in lay.step_table[cell] if c >= 0), key=lambda c: dist[c])
                if slippery >> nxt & 1:
                    slippery &= ~(1 << nxt)
                    if read >> nxt & 1:
                        robot_errors |= 1 << nxt  # a false alarm of the robot's
                cell = nxt
        human = grid.human_errors
        return GridMap(layout=lay, slippery=slippery, human_errors=human,
                       robot_errors=robot_errors)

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


def fit_tilt(maps: list[GridMap], prior: MapPrior, *, rounds: int = 8, chains: int = 6,
             steps_per_cell: float = 20.0, seed: int = 0) -> tuple[MapTilt, list[str]]:
    """Fit ``lam`` and the pattern weights to the sampler the planner runs: on each map's
    layout, with nothing known, ``TiltedSampler.sample`` (a chain of ``steps_per_cell`` steps
    per free cell from the robot-view start) must show the maps' mean detour and pattern
    frequencies. Chains this short are not at equilibrium (longer ones drift to longer
    detours under the same tilt), so the fit is of what the planner actually draws; each
    round moves the parameters by the gap (a Newton step on the mean detour, a log-ratio step
    on the patterns)."""
    rng = random.Random(seed)
    oracles = {grid.layout.name: DistanceOracle(grid.layout) for grid in maps}
    nothing = RobotKnowledge(seen=0, revealed=0, believed_slippery=0)
    probe = {g.layout.name: TiltedSampler(g.layout, prior, oracles[g.layout.name],
                                          MapTilt(0.0, (0.0,) * 4)) for g in maps}
    data = [probe[g.layout.name].statistics(g) for g in maps]
    target_detour = sum(d for d, _ in data) / len(data)
    target = [1.0] * 4
    for _, p in data:
        target[p] += 1
    target_freq = [c / sum(target) for c in target]
    tilt = MapTilt(0.0, (0.0,) * 4, steps_per_cell=steps_per_cell)
    log: list[str] = []
    low, high = 0.0, math.inf
    for step in range(rounds):
        detours: list[int] = []
        counts = [0.5] * 4
        for grid in maps:
            sampler = TiltedSampler(grid.layout, prior, oracles[grid.layout.name], tilt)
            for _ in range(chains):
                world = sampler.sample(nothing, rng)
                d, p = sampler.statistics(world)
                detours.append(d)
                counts[p] += 1
        mean = sum(detours) / len(detours)
        freq = [c / sum(counts) for c in counts]
        log.append(f"round={step} lam={tilt.lam:.3f} chain_detour={mean:.2f} "
                   f"maps={target_detour:.2f} chain_patterns="
                   f"{','.join(f'{f:.3f}' for f in freq)} maps="
                   f"{','.join(f'{f:.3f}' for f in target_freq)}")
        # the mean detour rises with lam: bisect on it
        if mean < target_detour:
            low = tilt.lam
        else:
            high = tilt.lam
        lam = (low + high) / 2 if high < math.inf else max(1.0, 2 * tilt.lam)
        betas = [b + math.log(t / f) for b, t, f in
                 zip(tilt.pattern_log_weights, target_freq, freq, strict=True)]
        tilt = MapTilt(lam, tuple(b - betas[0] for b in betas),  # type: ignore[arg-type]
                       steps_per_cell=steps_per_cell)
    return tilt, log
