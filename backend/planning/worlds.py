"""The robot's uncertainty about the map: a perception model and a sampler of complete worlds.

The robot knows its perception is imperfect. A ``MapPrior`` says how common slippery cells are
and how often each agent misreads a cell (a safe cell read as slippery is a false positive, a
slippery cell read as safe a false negative; the human misreads fogged cells far more often).
Given what the robot has seen and what has been revealed, the truth of every cell follows by
Bayes' rule, independently per cell:

* holes, and cells revealed by a walk, a fall or the sensor: known exactly;
* cells the robot has read: P(slippery | reading) from the prior and its error rates; the
  reading itself is kept (an agent's errors are fixed per cell, so a re-read cell reads the
  same);
* unseen cells: the prior, with the robot's future reading drawn from its error rates.

The human's readings are never observed by the robot, so they are drawn from the human's
error rates (fog or clear). Worlds whose goal cannot be reached are rejected (the map loader
refuses such maps, so the truth never is one).

Independent cells miss how study maps are made: the paper's maps and the study generator place
errors on and beside the true route so that an agent's own view shows no way to the goal (on 9
of the paper's 13 study maps the robot's full view has none, on 6 the human's; independent
cells at the same rates draw that in about a quarter of worlds). ``MapPrior.views_cut_off``
holds the frequencies of the four patterns (robot's view cut off or not, human's cut off or
not) counted on the maps; the sampler then keeps a draw with a probability that turns the
independent prior's pattern frequencies on this layout (``WorldSampler.base_patterns``,
measured once per layout) into those: the closest prior to the independent one (least
relative entropy) with the maps' joint structure. It is still sampled by rejection, so
conditioning on what the robot has seen stays exact. The root weighs the sampled worlds by the
human's proposals (``backend.policies.planner``).
"""

from __future__ import annotations

import random
from collections.abc import Iterable
from dataclasses import dataclass, field, replace
from functools import lru_cache

from backend.domain.grid import GridMap, Layout, cells_of
from backend.domain.paths import UNREACHABLE, DistanceOracle


@dataclass(frozen=True)
class PerceptionModel:
    false_positive: float  # P(reads slippery | safe)
    false_negative: float  # P(reads safe | slippery)

    def __post_init__(self) -> None:
        for name in ("false_positive", "false_negative"):
            value = getattr(self, name)
            if not 0.0 <= value < 1.0:
                raise ValueError(f"{name} must lie in [0, 1), got {value!r}")
        if self.false_positive + self.false_negative >= 1.0:
            raise ValueError("false_positive + false_negative must be below 1 (a reading "
                             "must say more than a coin)")


# The four patterns of ``views_cut_off``, indexed 2 * robot_cut + human_cut.
PATTERNS = ("both_open", "human_cut_off", "robot_cut_off", "both_cut_off")
# Counted on the paper's 13 study maps MAP1..MAP13 (MAP0, the demo map, has no robot errors):
# 113 slippery of 682 ice cells; the robot misreads 36 of 569 safe and 29 of 113 slippery
# cells; the human misreads 39 of 257 safe and 39 of 61 slippery fogged cells, 8 of 312 safe
# and 5 of 52 slippery clear ones. The full views: both open on 3 maps, only the human's cut
# off on 1, only the robot's on 4, both on 5; with one pseudo-count per pattern (the posterior
# mean under a uniform Dirichlet: 13 maps are few) that is 4, 2, 5 and 6 of 17.
# ``derive_prior`` recomputes all of them from any maps.
PAPER_VIEWS_CUT_OFF = (4 / 17, 2 / 17, 5 / 17, 6 / 17)


@dataclass(frozen=True)
class MapPrior:
    slippery_rate: float = 0.166
    robot: PerceptionModel = field(default_factory=lambda: PerceptionModel(0.063, 0.257))
    human_fog: PerceptionModel = field(default_factory=lambda: PerceptionModel(0.152, 0.639))
    human_clear: PerceptionModel = field(default_factory=lambda: PerceptionModel(0.026, 0.096))
    # how often each agent's full view shows no way to the goal (``PATTERNS``); None: cells
    # independent. Off by default: with truths as easy as independent cells draw them, a view
    # that shows no way is best explained by a false alarm on the short way, which makes the
    # robot trust a cell it reads as slippery too much (docs/simulation-results.md, "Issue 27");
    # ``PAPER_VIEWS_CUT_OFF`` is the paper's maps' figure
    views_cut_off: tuple[float, float, float, float] | None = None

    def __post_init__(self) -> None:
        if not 0.0 < self.slippery_rate < 1.0:
            raise ValueError(f"slippery_rate must lie in (0, 1), got {self.slippery_rate!r}")
        views = self.views_cut_off
        if views is not None and (len(views) != 4 or not all(0.0 < v < 1.0 for v in views)
                                  or not abs(sum(views) - 1.0) < 1e-6):
                raise ValueError("views_cut_off must be four frequencies in (0, 1) that sum "
                                 f"to 1 (one per pattern: {', '.join(PATTERNS)})")

    def independent(self) -> MapPrior:
        """The same rates with independent cells (no joint structure)."""
        return replace(self, views_cut_off=None)

    def p_slippery(self, read_slippery: bool) -> float:
        """P(slippery | the robot's reading)."""
        p, r = self.slippery_rate, self.robot
        if read_slippery:
            hit, false = p * (1 - r.false_negative), (1 - p) * r.false_positive
        else:
            hit, false = p * r.false_negative, (1 - p) * (1 - r.false_positive)
        return hit / (hit + false)


def _rate(hits: int, total: int) -> float:
    return hits / total if total else 0.0


def derive_prior(maps: Iterable[GridMap]) -> MapPrior:
    """The prior as counted on ``maps``: the share of slippery ice cells and each agent's
    misreading rates (the human's split by fog)."""
    n = {"safe": 0, "slip": 0, "r_fp": 0, "r_fn": 0}
    human = {(fog, slip): [0, 0] for fog in (True, False) for slip in (True, False)}
    patterns = [1, 1, 1, 1]  # one pseudo-count each (the uniform Dirichlet's posterior mean)
    for grid in maps:
        lay = grid.layout
        patterns[view_pattern(DistanceOracle(lay), grid)] += 1
        ends = (1 << lay.start) | (1 << lay.goal)
        for cell in range(lay.size):
            if (lay.holes | ends) >> cell & 1:
                continue
            slip = bool(grid.slippery >> cell & 1)
            n["slip" if slip else "safe"] += 1
            if grid.robot_errors >> cell & 1:
                n["r_fn" if slip else "r_fp"] += 1
            counts = human[(bool(lay.fog >> cell & 1), slip)]
            counts[0] += grid.human_errors >> cell & 1
            counts[1] += 1
    if not n["slip"] or not n["safe"]:
        raise ValueError("the maps need both safe and slippery ice cells")

    def human_model(fog: bool) -> PerceptionModel:
        fp, fn = human[(fog, False)], human[(fog, True)]
        return PerceptionModel(_rate(*fp), _rate(*fn))

    return MapPrior(
        slippery_rate=n["slip"] / (n["slip"] + n["safe"]),
        robot=PerceptionModel(_rate(n["r_fp"], n["safe"]), _rate(n["r_fn"], n["slip"])),
        human_fog=human_model(True),
        human_clear=human_model(False),
        views_cut_off=tuple(c / sum(patterns) for c in patterns),  # type: ignore[arg-type]
    )


def view_pattern(oracle: DistanceOracle, grid: GridMap) -> int:
    """Which of ``PATTERNS`` a complete map shows: 2 * (the robot's full view has no way to
    the goal) + (the human's has none)."""
    lay = grid.layout
    robot = oracle.distances(lay.holes | grid.robot_perceived_slippery)[lay.start]
    human = oracle.distances(lay.holes | grid.human_perceived_slippery)[lay.start]
    return 2 * (robot >= UNREACHABLE) + (human >= UNREACHABLE)


@dataclass(frozen=True)
class RobotKnowledge:
    """What the robot knows about the map (all bitmasks): the cells it has read, the cells
    whose truth is revealed, and what it believes slippery (its readings of unrevealed cells,
    the truth of revealed ones)."""

    seen: int
    revealed: int
    believed_slippery: int


class WorldSampler:
    """Draws complete maps (truth and both agents' errors) consistent with ``RobotKnowledge``."""

    BASE_DRAWS = 400  # unconditional draws that measure the layout's pattern frequencies

    def __init__(self, layout: Layout, prior: MapPrior, oracle: DistanceOracle, *,
                 max_tries: int = 400, seed: int = 0) -> None:
        """``seed`` fixes the draws that measure the layout's pattern frequencies (so the
        same layout always gets the same acceptance rates)."""
        self.layout = layout
        self.prior = prior
        self.oracle = oracle
        self.max_tries = max_tries
        ends = (1 << layout.start) | (1 << layout.goal)
        self._ice = tuple(cells_of(((1 << layout.size) - 1) & ~(layout.holes | ends)))
        self._fog = layout.fog
        self._p_read = (prior.p_slippery(False), prior.p_slippery(True))
        self.rejected = 0  # samples refused because the goal was cut off
        self.base_patterns: tuple[float, ...] | None = None
        self._accept: tuple[float, ...] | None = None
        if prior.views_cut_off is not None:
            # the study server builds a policy per decision: measure each layout once
            self.base_patterns = _base_patterns(layout, prior, seed)
            ratio = [t / b for t, b in zip(prior.views_cut_off, self.base_patterns, strict=True)]
            self._accept = tuple(r / max(ratio) for r in ratio)

    def sample(self, known: RobotKnowledge, rng: random.Random) -> GridMap:
        grid = self._draw(known, rng)
        for _ in range(self.max_tries - 1):
            if self._keeps(grid, rng):
                return grid
            self.rejected += 1
            grid = self._draw(known, rng)
        return grid  # the evidence leaves almost no such world: plan on this one anyway

    def _reachable(self, grid: GridMap) -> bool:
        lay = self.layout
        return self.oracle.distances(lay.holes | grid.slippery)[lay.start] < UNREACHABLE

    def _keeps(self, grid: GridMap, rng: random.Random) -> bool:
        if not self._reachable(grid):
            return False
        accept = self._accept
        return accept is None or rng.random() < accept[view_pattern(self.oracle, grid)]

    def measure_patterns(self, rng: random.Random) -> tuple[float, ...]:
        """The independent prior's pattern frequencies on this layout (reachable truths
        only), with half a pseudo-count each so that no pattern reads as impossible."""
        counts = [0.5] * 4
        nothing = RobotKnowledge(seen=0, revealed=0, believed_slippery=0)
        drawn = 0
        for _ in range(self.BASE_DRAWS * 5):
            grid = self._draw(nothing, rng)
            if not self._reachable(grid):
                continue
            counts[view_pattern(self.oracle, grid)] += 1
            drawn += 1
            if drawn >= self.BASE_DRAWS:
                break
        total = sum(counts)
        return tuple(c / total for c in counts)

    def consistent(self, grid: GridMap, known: RobotKnowledge) -> bool:
        """Whether a world drawn earlier still agrees with ``known`` (then it remains a draw
        from the posterior: rejection keeps exactly the consistent ones)."""
        readings = grid.robot_perceived_slippery
        unrevealed = known.seen & ~known.revealed
        return ((grid.slippery ^ known.believed_slippery) & known.revealed) == 0 and (
            (readings ^ known.believed_slippery) & unrevealed) == 0

    def _draw_cell(self, cell: int, known: RobotKnowledge,
                   rng: random.Random) -> tuple[bool, bool, bool]:
        """One cell as ``_draw`` draws it: (slippery, the robot misreads it, the human does)."""
        bit = 1 << cell
        prior = self.prior
        robot_wrong = False
        if known.revealed & bit:
            slip = bool(known.believed_slippery & bit)
        elif known.seen & bit:
            slip = rng.random() < self._p_read[1 if known.believed_slippery & bit else 0]
            robot_wrong = slip != bool(known.believed_slippery & bit)
        else:
            slip = rng.random() < prior.slippery_rate
            robot_wrong = rng.random() < (prior.robot.false_negative if slip
                                          else prior.robot.false_positive)
        human = prior.human_fog if self._fog & bit else prior.human_clear
        human_wrong = rng.random() < (human.false_negative if slip else human.false_positive)
        return slip, robot_wrong, human_wrong

    def _draw(self, known: RobotKnowledge, rng: random.Random) -> GridMap:
        prior = self.prior
        p_unseen = prior.slippery_rate
        r_fp, r_fn = prior.robot.false_positive, prior.robot.false_negative
        fog_model, clear_model = prior.human_fog, prior.human_clear
        p_read = self._p_read
        seen, revealed, believed, fog = known.seen, known.revealed, known.believed_slippery, \
            self._fog
        slippery = robot_errors = human_errors = 0
        for cell in self._ice:
            bit = 1 << cell
            if revealed & bit:
                slip = bool(believed & bit)
            elif seen & bit:
                slip = rng.random() < p_read[1 if believed & bit else 0]
                if slip != bool(believed & bit):
                    robot_errors |= bit
            else:
                slip = rng.random() < p_unseen
                if rng.random() < (r_fn if slip else r_fp):
                    robot_errors |= bit
            if slip:
                slippery |= bit
            human = fog_model if fog & bit else clear_model
            if rng.random() < (human.false_negative if slip else human.false_positive):
                human_errors |= bit
        return GridMap(layout=self.layout, slippery=slippery, human_errors=human_errors,
                       robot_errors=robot_errors)


@lru_cache(maxsize=64)
def _base_patterns(layout: Layout, prior: MapPrior, seed: int) -> tuple[float, ...]:
    """The independent prior's pattern frequencies on ``layout`` (``measure_patterns``)."""
    sampler = WorldSampler(layout, prior.independent(), DistanceOracle(layout))
    return sampler.measure_patterns(random.Random(seed))


# ``derive_prior`` on 60 maps of the study generator's defaults (``generate_map_set(60,
# seed=99, **GeneratedMapsConfig().generator_options())``): what a study's generated maps are
# made of. Their human misreads far more fogged slippery cells than the paper's (0.80).
STUDY_PRIOR = MapPrior(
    slippery_rate=0.1698,
    robot=PerceptionModel(0.0455, 0.3333),
    human_fog=PerceptionModel(0.1515, 0.7992),
    human_clear=PerceptionModel(0.0166, 0.1174),
)
