"""Calibration of the planner's predictions (issue 27, item 1): does what Bayes-POMCP believes
happen as often as it believes? ``bench/calibration.py`` is the command line.

Two parts:

* statistics, pure functions of (predicted, observed, round) samples: ``reliability`` bins
  them by predicted value and compares each bin's mean prediction with what was observed,
  ``format_reliability`` prints the table;
* collectors: ``play_calibration_round`` plays one seeded round with a ``RecordingPolicy``
  (a thin wrapper around ``PlannerPolicy``) and turns every searched decision into samples.
  ``read_planner`` is the one function that reads the planner's internals; reading them
  draws no randomness and changes nothing the planner uses.

What is predicted, at each decision where the robot searched:

* ``slippery|...``: for each ice cell whose truth is not revealed, the share of the root
  particles' worlds in which it is slippery, against the true map; split by what the robot
  reads there (slippery, safe) and cells it has not seen;
* ``misread|...``: for each unrevealed ice cell, the share of root worlds in which the human
  misreads it, against the true map's human errors; split into fogged and clear cells;
* ``next proposal``: the share of the simulated transitions through the chosen robot action
  that lead to each next human action (-1: the round ends), against the proposal that
  followed. Each decision adds one sample per action that was possible: predicted above 0,
  legal for the human after the turn (the actions a simulated human chooses from), or the
  round ending. A transition is counted by the particle it left in the child it reached
  (not by visit counts: the search's prior adds pretend visits that no transition made);
  transitions that end the round leave none, and whether a turn ends the round is fixed by
  the world, so that share is the root worlds'. Decisions whose chosen action the search
  never simulated (only pretend visits) give no sample;
* ``next proposal (top)``: the largest of those shares, against whether that action came;
* ``team falls``: the share of those transitions in which the team fell, against the turn's
  outcome (the round-ending share again from the root worlds);
* ``root value``: the chosen action's value against the realised discounted return-to-go
  from that turn (the rules' turn rewards, discounted by the planner's gamma; rounds cut off
  by the runner's turn limit are left out).

Samples are not independent: a round contributes one sample per cell per decision and many
decisions, and every round on a map meets the same truth, so the binomial standard error ``se``
of a bin (sqrt(p(1-p)/n)) understates the uncertainty. Each bin therefore also shows
``se_cl``, the standard error of its gap clustered by map (or by round: ``cluster_by``; the
samples of one cluster may be correlated in any way, clusters are independent), and judges
its gap by ``z = gap / max(se, se under calibration, se_cl)`` where the standard error under
calibration is sqrt(sum p(1-p))/n (so a bin whose observed frequency is 0 or 1 is not judged
with a standard error of 0); a bin of certain predictions (all 0 or all 1) is miscalibrated
as soon as one of them fails. A bin is within its standard errors when |z| <= 2; the verdict
also tests all bins at once (chi-square of the z's, since with ten bins one outside 2 SE is
common by chance). With few maps, clustering by map has few clusters and its SE is itself
uncertain: read the verdicts of a run on two maps as a smoke test, not as a finding.
"""

from __future__ import annotations

import functools
import math
import random
import statistics
from collections import Counter, defaultdict
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any, Literal

from scipy.stats import chi2

from backend.domain import Game, GridMap, RobotView, RoundParams, cells_of
from backend.domain.views import informative_actions
from backend.episodes import RoundResult, play_round
from backend.humans import parse_population
from backend.map_library import load_maps
from backend.planning.pomcp import PlannerConfig
from backend.planning.team_model import TeamModel, TeamState
from backend.policies.base import RobotDecision
from backend.policies.planner import PlannerPolicy, WorldModel, bayes_pomcp

PAPER_MAPS = tuple(f"MAP{i}" for i in range(1, 14))
DEFAULT_POPULATION = "static:psi=0.7,theta=beta(75,25)"

SLIPPERY_READS_SLIPPERY = "slippery|robot reads slippery"
SLIPPERY_READS_SAFE = "slippery|robot reads safe"
SLIPPERY_UNSEEN = "slippery|robot has not seen"
MISREAD_FOG = "misread|fog"
MISREAD_CLEAR = "misread|clear"
NEXT_PROPOSAL = "next proposal"
NEXT_PROPOSAL_TOP = "next proposal (top)"
TEAM_FALLS = "team falls"
ROOT_VALUE = "root value"
QUANTITIES = (SLIPPERY_READS_SLIPPERY, SLIPPERY_READS_SAFE, SLIPPERY_UNSEEN, MISREAD_FOG,
              MISREAD_CLEAR, NEXT_PROPOSAL, NEXT_PROPOSAL_TOP, TEAM_FALLS, ROOT_VALUE)
CELL_QUANTITIES = QUANTITIES[:5]

Kind = Literal["probability", "value"]
ClusterBy = Literal["round", "map"]
Z_LIMIT = 2.0  # a bin is within its standard errors when |gap| <= 2 SE
P_LIMIT = 0.01  # below this chi-square p-value the bins' gaps are more than chance


@dataclass(frozen=True)
class Sample:
    quantity: str
    round_id: int  # the round it came from (samples of one round are not independent)
    predicted: float
    observed: float  # 0 or 1 for probabilities, the realised return for the value
    item: int = -1  # the cell, for the cell quantities
    map_id: int = -1  # the map it was played on (-1: unknown, each round its own)

    def cluster(self, by: ClusterBy) -> int:
        return self.map_id if by == "map" and self.map_id >= 0 else self.round_id


# --- statistics --------------------------------------------------------------------------


def clustered_se(values: Sequence[float], clusters: Sequence[int]) -> float:
    """The standard error of the mean of ``values`` when values of one cluster may be
    correlated (the sandwich estimator with the G/(G-1) correction); nan below 2 clusters."""
    n = len(values)
    sums: dict[int, float] = defaultdict(float)
    if n == 0:
        return math.nan
    mean = math.fsum(values) / n
    for value, cluster in zip(values, clusters, strict=True):
        sums[cluster] += value - mean
    g = len(sums)
    if g < 2:
        return math.nan
    return math.sqrt(g / (g - 1) * math.fsum(s * s for s in sums.values())) / n


@dataclass(frozen=True)
class Bin:
    lo: float
    hi: float
    n: int
    clusters: int  # rounds (or maps) the bin's samples come from
    mean_predicted: float
    observed: float  # observed frequency, or mean realised value
    se: float  # sqrt(p(1-p)/n) of the observed frequency; for values sd(gap)/sqrt(n)
    se_null: float  # sqrt(sum p(1-p))/n: the observed frequency's SE if calibrated
    se_cluster: float  # SE of the gap clustered by round (or map); nan below 2

    @property
    def gap(self) -> float:
        return self.observed - self.mean_predicted

    @property
    def scale(self) -> float:
        """The standard error the gap is judged by (nan when none can be computed)."""
        finite = [s for s in (self.se, self.se_null, self.se_cluster) if math.isfinite(s)]
        return max(finite) if finite else math.nan

    @property
    def z(self) -> float:
        """The gap over ``scale``; infinite when certain predictions (all 0 or all 1: no
        variance if calibrated, however the samples are correlated) did not all come true."""
        gap, scale = self.gap, self.scale
        if abs(gap) <= 1e-12:
            return 0.0
        if self.se_null == 0:
            return math.copysign(math.inf, gap)
        if math.isnan(scale):
            return math.nan
        return math.copysign(math.inf, gap) if scale == 0 else gap / scale

    @property
    def ok(self) -> bool | None:
        """|gap| <= 2 SE; None when the bin is too small to judge."""
        z = self.z
        return None if math.isnan(z) else abs(z) <= Z_LIMIT


@dataclass(frozen=True)
class Reliability:
    quantity: str
    kind: Kind
    cluster_by: ClusterBy
    bins: tuple[Bin, ...]
    n: int
    rounds: int
    maps: int  # 0 when the samples name no map
    items: int  # distinct (round, cell) pairs; 0 when the samples are not per cell
    map_items: int  # distinct (map, cell) pairs
    mean_predicted: float
    mean_observed: float
    mean_gap_se: float  # SE of the overall mean gap, clustered as the bins are
    ece: float  # count-weighted mean |gap| over the bins

    @property
    def judged(self) -> tuple[Bin, ...]:
        return tuple(b for b in self.bins if b.ok is not None)

    @property
    def outside(self) -> tuple[Bin, ...]:
        return tuple(b for b in self.bins if b.ok is False)

    @property
    def chi_square(self) -> tuple[float, int, float]:
        """(sum of z^2 over the judged bins, their number, the p-value under calibration)."""
        zs = [b.z for b in self.judged]
        if not zs:
            return math.nan, 0, math.nan
        stat = math.fsum(z * z for z in zs)
        p = 0.0 if math.isinf(stat) else float(chi2.sf(stat, len(zs)))
        return stat, len(zs), p

    @property
    def status(self) -> str:
        """"calibrated" (every judged bin within 2 SE), "consistent" (some outside, but no
        more than chance allows: chi-square p >= 0.01), "miscalibrated", or "no data"."""
        if not self.judged:
            return "no data"
        if not self.outside:
            return "calibrated"
        return "consistent" if self.chi_square[2] >= P_LIMIT else "miscalibrated"

    @property
    def verdict(self) -> str:
        status = self.status
        judged, outside = self.judged, self.outside
        p = self.chi_square[2]
        if status == "no data":
            return "no data: too few predictions to judge"
        if status == "calibrated":
            return f"calibrated: all {len(judged)} judged bins within 2 SE"
        what = f"{len(outside)} of {len(judged)} bins outside 2 SE (chi-square p={p:.2g})"
        if status == "consistent":
            return f"consistent with calibration: {what}, no more than chance allows"
        worst = max(outside, key=lambda b: abs(b.gap))
        return (f"MISCALIBRATED: {what}; largest gap {_range(worst, self.kind)}: predicted "
                f"{_num(worst.mean_predicted, self.kind)}, observed "
                f"{_num(worst.observed, self.kind)}")


def reliability(quantity: str, samples: Iterable[Sample], *, kind: Kind = "probability",
                n_bins: int = 10, cluster_by: ClusterBy = "round") -> Reliability:
    """Bin ``samples`` by prediction: probabilities in ``n_bins`` equal bins of [0, 1], values
    in ``n_bins`` equal bins from the smallest to the largest prediction. Empty bins are left
    out. ``cluster_by`` names the unit whose samples may be correlated (for the cell
    quantities the map: every round on a map meets the same truth)."""
    rows = [s for s in samples if s.quantity == quantity]
    if n_bins < 1:
        raise ValueError("n_bins must be at least 1")
    if kind == "probability":
        lo, hi = 0.0, 1.0
        for s in rows:
            if not 0.0 <= s.predicted <= 1.0:
                raise ValueError(f"{quantity}: a predicted probability {s.predicted!r} "
                                 "outside [0, 1]")
    elif rows:
        lo, hi = min(s.predicted for s in rows), max(s.predicted for s in rows)
    else:
        lo, hi = 0.0, 1.0
    width = (hi - lo) / n_bins
    grouped: dict[int, list[Sample]] = defaultdict(list)
    for s in rows:
        index = min(int((s.predicted - lo) / width), n_bins - 1) if width > 0 else 0
        grouped[index].append(s)
    bins = tuple(_bin(lo + i * width, lo + (i + 1) * width if width > 0 else hi,
                      grouped[i], kind, cluster_by) for i in sorted(grouped))
    n = len(rows)
    gaps = [s.observed - s.predicted for s in rows]
    ece = math.fsum(b.n * abs(b.gap) for b in bins) / n if n else math.nan
    return Reliability(
        quantity=quantity, kind=kind, cluster_by=cluster_by, bins=bins, n=n,
        rounds=len({s.round_id for s in rows}),
        maps=len({s.map_id for s in rows if s.map_id >= 0}),
        items=len({(s.round_id, s.item) for s in rows if s.item >= 0}),
        map_items=len({(s.map_id, s.item) for s in rows if s.item >= 0 and s.map_id >= 0}),
        mean_predicted=statistics.fmean(s.predicted for s in rows) if rows else math.nan,
        mean_observed=statistics.fmean(s.observed for s in rows) if rows else math.nan,
        mean_gap_se=clustered_se(gaps, [s.cluster(cluster_by) for s in rows]),
        ece=ece,
    )


def _bin(lo: float, hi: float, rows: Sequence[Sample], kind: Kind, by: ClusterBy) -> Bin:
    n = len(rows)
    predicted = [s.predicted for s in rows]
    observed = [s.observed for s in rows]
    mean_p = math.fsum(predicted) / n
    mean_o = math.fsum(observed) / n
    gaps = [o - p for o, p in zip(observed, predicted, strict=True)]
    if kind == "probability":
        se = math.sqrt(max(0.0, mean_o * (1 - mean_o)) / n)
        se_null = math.sqrt(math.fsum(p * (1 - p) for p in predicted)) / n
    else:
        se = statistics.stdev(gaps) / math.sqrt(n) if n > 1 else math.nan
        se_null = math.nan
    clusters = [s.cluster(by) for s in rows]
    return Bin(lo, hi, n, len(set(clusters)), mean_p, mean_o, se, se_null,
               clustered_se(gaps, clusters))


def _num(value: float, kind: Kind) -> str:
    return f"{value:.3f}" if kind == "probability" else f"{value:.2f}"


def _range(b: Bin, kind: Kind) -> str:
    digits = 1 if kind == "probability" else 2
    close = "]" if b.hi >= 1.0 and kind == "probability" else ")"
    return f"[{b.lo:.{digits}f},{b.hi:.{digits}f}{close}"


def _se(value: float) -> str:
    return "-" if math.isnan(value) else f"{value:.3f}"


def format_reliability(table: Reliability) -> str:
    """The reliability table of one quantity, its expected calibration error and verdict."""
    kind = table.kind
    what = "observed" if kind == "probability" else "realised"
    where = f"{table.rounds} rounds" + (f" on {table.maps} maps" if table.maps else "")
    if table.items:
        where += f"; {table.items} distinct (round, cell)"
        where += f", {table.map_items} distinct (map, cell)" if table.map_items else ""
    lines = [f"== {table.quantity} ==  ({table.n} predictions from {where})"]
    if not table.bins:
        lines.append("no predictions")
        return "\n".join(lines)
    width = 15 if kind == "value" else 11
    unit = table.cluster_by + "s"
    lines.append(f"{'bin':<{width}} {'n':>6} {unit:>6} {'mean_pred':>9} {what:>9} "
                 f"{'se':>7} {'se_cl':>7} {'gap':>8} {'z':>6}  ok")
    for b in table.bins:
        ok = "-" if b.ok is None else ("yes" if b.ok else "NO")
        z = b.z
        z_text = "-" if math.isnan(z) else ("inf" if math.isinf(z) else f"{z:.2f}")
        lines.append(f"{_range(b, kind):<{width}} {b.n:>6} {b.clusters:>6} "
                     f"{_num(b.mean_predicted, kind):>9} {_num(b.observed, kind):>9} "
                     f"{_se(b.se):>7} {_se(b.se_cluster):>7} {b.gap:>8.3f} {z_text:>6}  {ok}")
    stat, df, p = table.chi_square
    unit = "" if kind == "probability" else " points"
    lines.append(f"ECE {table.ece:.4f}{unit}; chi-square {stat:.1f} on {df} bins, "
                 f"p={p:.3g}" if df else f"ECE {table.ece:.4f}{unit}")
    lines.append(f"verdict: {table.verdict}")
    return "\n".join(lines)


def format_value_summary(table: Reliability, samples: Sequence[Sample]) -> str:
    """Mean predicted root value against mean realised return, with the difference's SEs."""
    gaps = [s.observed - s.predicted for s in samples if s.quantity == table.quantity]
    naive = statistics.stdev(gaps) / math.sqrt(len(gaps)) if len(gaps) > 1 else math.nan
    return (f"{table.quantity}: mean predicted {table.mean_predicted:.2f}, mean realised "
            f"{table.mean_observed:.2f}, mean difference (realised - predicted) "
            f"{table.mean_observed - table.mean_predicted:.2f} ± {_se(table.mean_gap_se)} "
            f"(SE clustered by {table.cluster_by}; {_se(naive)} if the decisions were "
            "independent)")


# --- collectors --------------------------------------------------------------------------


@dataclass(frozen=True)
class PlannerReading:
    """What one searched decision's tree predicts."""

    worlds: Mapping[tuple[int, int], int]  # (slippery, human_errors) -> root particles
    # next human action (-1: the round ends) -> probability; None: the tree holds no
    # simulated transition through the chosen action to read it from
    next_human: Mapping[int, float] | None
    fall: float
    value: float

    def share(self, cell: int, *, human_errors: bool = False) -> float:
        """The share of root worlds in which ``cell`` is slippery (or the human misreads it)."""
        total = sum(self.worlds.values())
        bit = 1 << cell
        hits = sum(w for (slip, err), w in self.worlds.items()
                   if (err if human_errors else slip) & bit)
        return hits / total


def read_planner(policy: PlannerPolicy, chosen: int) -> PlannerReading | None:
    """The one place that reads the planner's internals (update it if they are renamed):
    ``policy._planner`` (the POMCP), its root's particles (``TeamState``s whose ``game.grid``
    is one complete world) and the chosen action's node: its value, and its children (one
    per observation), each holding one particle per simulated transition that reached it
    (up to the planner's per-node cap). The transitions are counted by those particles, not
    by visit counts: the search's prior gives nodes pretend visits that no transition made.
    A transition that ends the round leaves no child; whether the turn ends the round (and
    with a fall) is fixed by the world, so that share is read from the root's worlds. None
    when the chosen action is not in the tree."""
    planner = policy._planner
    if planner is None or not planner.root.actions:
        return None
    node = planner.root.actions.get(chosen)
    if node is None or node.n == 0:
        return None
    model = planner.model
    fallback = model.game if isinstance(model, TeamModel) else None
    worlds: Counter[tuple[int, int]] = Counter()
    weights: Counter[int] = Counter()
    by_id: dict[int, tuple[Game, TeamState]] = {}
    for particle in planner.root.particles:
        game = particle.game or fallback
        assert game is not None, "a root particle names no world"
        worlds[(game.grid.slippery, game.grid.human_errors)] += 1
        weights[id(game)] += 1
        by_id[id(game)] = (game, particle)
    total = ends = ends_falling = falls_on = 0
    for key, weight in weights.items():
        game, particle = by_id[key]
        after, _ = game.step(particle.world, particle.human, chosen)
        total += weight
        if after.done:
            ends += weight
            ends_falling += weight if after.prev_fell else 0
        elif after.prev_fell:
            falls_on += weight
    p_end = ends / total
    per_human: Counter[int] = Counter()
    moved = fell = 0
    for child in node.children.values():
        for state in child.particles:
            per_human[state.human] += 1
            fell += 1 if state.world.prev_fell else 0
            moved += 1
    if moved:
        next_human: dict[int, float] | None = {
            a: (1 - p_end) * c / moved for a, c in per_human.items()}
        fall_on = fell / moved
    else:  # no simulated transition went on: the root's worlds say whether the team falls
        next_human = None
        fall_on = falls_on / (total - ends) if total > ends else 0.0
    if p_end == 1:
        next_human = {-1: 1.0}
    elif p_end and next_human is not None:
        next_human[-1] = p_end
    return PlannerReading(
        worlds=dict(worlds),
        next_human=next_human,
        fall=ends_falling / total + (1 - p_end) * fall_on,
        value=node.value,
    )


@dataclass(frozen=True)
class DecisionRecord:
    view: RobotView
    searched: bool
    reading: PlannerReading | None  # None: no search, or nothing to read


class RecordingPolicy:
    """A ``RobotPolicy`` that delegates to a ``PlannerPolicy`` and reads its tree after
    every decision (without drawing randomness or changing its state)."""

    def __init__(self, inner: PlannerPolicy) -> None:
        self.inner = inner
        self.name = inner.name
        self.records: list[DecisionRecord] = []

    def reset(self) -> None:
        self.inner.reset()
        self.records = []

    def decide(self, view: RobotView, rng: random.Random) -> RobotDecision:
        decision = self.inner.decide(view, rng)
        searched = bool(decision.info.get("searched"))
        reading = read_planner(self.inner, int(decision.action)) if searched else None
        self.records.append(DecisionRecord(view, searched, reading))
        return decision

    def describe(self) -> dict[str, Any]:
        return self.inner.describe()

    def snapshot(self) -> dict[str, Any]:
        return self.inner.snapshot()

    def restore(self, state: Mapping[str, Any]) -> None:
        self.inner.restore(state)


def returns_to_go(result: RoundResult, gamma: float, sign: float = 1.0) -> list[float]:
    """For every turn, sign * sum_k gamma^k * reward of turn t+k to the end of the round."""
    out = [0.0] * len(result.steps)
    acc = 0.0
    for i in range(len(result.steps) - 1, -1, -1):
        acc = sign * result.steps[i].outcome.reward.total + gamma * acc
        out[i] = acc
    return out


@dataclass(frozen=True)
class RoundSamples:
    samples: list[Sample]
    turns: int
    searched: int  # decisions the robot searched for (the ones that give samples)
    unread: int  # ... of which the tree held nothing to read the next proposal from
    truncated: bool  # cut off by the turn limit (no realised return, left out of the value)


def samples_of_round(grid: GridMap, result: RoundResult, records: Sequence[DecisionRecord],
                     round_id: int, gamma: float, sign: float = 1.0,
                     map_id: int = -1) -> RoundSamples:
    """Every searched decision's predictions, paired with what happened in the round."""
    if len(records) != len(result.steps):
        raise ValueError("one decision record per turn is needed")
    lay = grid.layout
    game = Game(grid, result.params)
    ice = ((1 << lay.size) - 1) & ~(lay.holes | (1 << lay.start) | (1 << lay.goal))
    realised = returns_to_go(result, gamma, sign)
    out: list[Sample] = []
    unread = 0

    def sample(quantity: str, predicted: float, observed: float, item: int = -1) -> Sample:
        return Sample(quantity, round_id, predicted, observed, item, map_id)

    for i, record in enumerate(records):
        reading = record.reading
        if reading is None:
            unread += record.searched
            continue
        view, outcome = record.view, result.steps[i].outcome
        state = view.state
        unrevealed = ice & ~state.revealed
        seen = unrevealed & state.robot_seen
        groups = ((SLIPPERY_READS_SLIPPERY, seen & view.believed_slippery, False, grid.slippery),
                  (SLIPPERY_READS_SAFE, seen & ~view.believed_slippery, False, grid.slippery),
                  (SLIPPERY_UNSEEN, unrevealed & ~state.robot_seen, False, grid.slippery),
                  (MISREAD_FOG, unrevealed & lay.fog, True, grid.human_errors),
                  (MISREAD_CLEAR, unrevealed & ~lay.fog, True, grid.human_errors))
        for quantity, cells, errors, truth in groups:
            out += [sample(quantity, reading.share(c, human_errors=errors),
                           float(truth >> c & 1), c) for c in cells_of(cells)]
        # the proposal that followed: the next turn's, or -1 when the round ended here
        if i + 1 < len(result.steps):
            actual = int(result.steps[i + 1].outcome.human_action)
        elif result.final.done:
            actual = -1
        else:
            actual = None  # cut off by the turn limit: unknown
        dist = reading.next_human
        if dist is None:
            unread += 1
        elif actual is not None:
            possible = {-1, *(a for a, p in dist.items() if p > 0),
                        *(int(a) for a in informative_actions(game, outcome.after))}
            out += [sample(NEXT_PROPOSAL, dist.get(a, 0.0), float(a == actual))
                    for a in sorted(possible)]
            top = max(sorted(dist), key=lambda a: dist[a])
            out.append(sample(NEXT_PROPOSAL_TOP, dist[top], float(top == actual)))
        out.append(sample(TEAM_FALLS, reading.fall, float(outcome.fell)))
        if not result.truncated:
            out.append(sample(ROOT_VALUE, reading.value, realised[i]))
    searched = sum(r.searched for r in records)
    return RoundSamples(out, len(records), searched, unread, result.truncated)


@dataclass(frozen=True)
class RoundTask:
    map_name: str
    round_index: int
    round_id: int
    seed: int
    sims: int
    population: str = DEFAULT_POPULATION
    world_model: WorldModel = "belief"
    map_id: int = -1  # the map's number in the run (samples are clustered by it)


@functools.cache
def _maps() -> dict[str, GridMap]:
    return load_maps()


def round_seed(seed: int, map_name: str, round_index: int) -> int:
    """The seed of one round: fixed by the run's seed, the map and the round's number."""
    return random.Random(f"calibration:{seed}:{map_name}:{round_index}").getrandbits(64)


def play_calibration_round(task: RoundTask) -> RoundSamples:
    """Play one seeded round of Bayes-POMCP against the task's simulated human and return
    its samples. The population may hold several specs; rounds take them in turn."""
    grid = _maps()[task.map_name]
    factories = parse_population(task.population)
    human = factories[task.round_index % len(factories)].build(grid)
    config = replace(bayes_pomcp(PlannerConfig(n_sims=task.sims)),
                     world_model=task.world_model)
    policy = PlannerPolicy(config, true_map=grid if task.world_model == "true_map" else None)
    recorder = RecordingPolicy(policy)
    result = play_round(grid, human, recorder, RoundParams(),
                        random.Random(round_seed(task.seed, task.map_name, task.round_index)))
    return samples_of_round(grid, result, recorder.records, task.round_id,
                            policy.config.search.gamma, policy.config.sign, task.map_id)


def tables(samples: Sequence[Sample], n_bins: int = 10,
           cluster_by: ClusterBy = "round") -> list[Reliability]:
    """One reliability table per quantity, in ``QUANTITIES`` order."""
    return [reliability(q, samples, kind="value" if q == ROOT_VALUE else "probability",
                        n_bins=n_bins, cluster_by=cluster_by) for q in QUANTITIES]
