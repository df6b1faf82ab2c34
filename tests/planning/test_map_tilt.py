"""Issue 27: worlds with the maps' walls (the tilted prior) and leaves valued on them."""

from __future__ import annotations

import math
import random
import statistics

import pytest

from backend.domain import RoundParams
from backend.domain.paths import DistanceOracle
from backend.domain.rules import Game
from backend.domain.views import RobotView
from backend.episodes import play_round
from backend.humans import BetaSpec, StaticHuman
from backend.map_library import load_maps
from backend.planning.map_tilt import PAPER_TILT, MapTilt, TiltedSampler, fit_tilt
from backend.planning.pomcp import PlannerConfig
from backend.planning.walks import RobotWalker
from backend.planning.worlds import MapPrior, RobotKnowledge, WorldSampler
from backend.policies.base import RobotDecision
from backend.policies.planner import PlannerPolicy, bayes_pomcp

NOTHING = RobotKnowledge(seen=0, revealed=0, believed_slippery=0)
MAPS = ["MAP2", "MAP5", "MAP8", "MAP11"]


def _detours(names: list[str], tilted: bool, draws: int = 25) -> list[int]:
    library = load_maps()
    out = []
    for name in names:
        layout = library[name].layout
        oracle = DistanceOracle(layout)
        sampler = TiltedSampler(layout, MapPrior(), oracle, PAPER_TILT if tilted else
                                MapTilt(0.0, (0.0,) * 4, steps_per_cell=0.01))
        rng = random.Random(11)
        out += [sampler.statistics(sampler.sample(NOTHING, rng))[0] for _ in range(draws)]
    return out


def test_tilted_worlds_need_the_maps_detours_and_independent_ones_do_not() -> None:
    library = load_maps()
    maps = [library[f"MAP{i}"] for i in range(1, 14)]
    probe = TiltedSampler(maps[0].layout, MapPrior(), DistanceOracle(maps[0].layout), PAPER_TILT)
    truth = statistics.fmean(
        TiltedSampler(g.layout, MapPrior(), DistanceOracle(g.layout), PAPER_TILT)
        .statistics(g)[0] for g in maps)
    assert truth == pytest.approx(7.23, abs=0.01)  # the paper maps' own mean detour
    assert probe.tilt is PAPER_TILT
    tilted = statistics.fmean(_detours(MAPS, True))
    plain = statistics.fmean(_detours(MAPS, False))
    assert plain < 2.0
    assert tilted == pytest.approx(truth, abs=2.5)


def test_a_steering_walk_in_tilted_worlds_is_as_long_as_on_the_maps() -> None:
    library = load_maps()
    lengths = {"true": [], "tilted": [], "independent": []}
    for name in MAPS:
        grid = library[name]
        oracle = DistanceOracle(grid.layout)
        game = Game(grid, RoundParams(), oracle=oracle)
        start = game.initial_state()
        lengths["true"].append(RobotWalker(oracle).exact(game, start)[0])
        known = RobotKnowledge(start.robot_seen, start.revealed, game.robot_believed(start))
        for label, sampler in (("tilted", TiltedSampler(grid.layout, MapPrior(), oracle,
                                                         PAPER_TILT)),
                               ("independent", WorldSampler(grid.layout, MapPrior(), oracle))):
            rng = random.Random(5)
            for _ in range(20):
                world = Game(sampler.sample(known, rng), RoundParams(), oracle=oracle)
                moves = RobotWalker(oracle).exact(world, start)[0]
                if math.isfinite(moves):
                    lengths[label].append(moves)
    true, tilted, plain = (statistics.fmean(lengths[k]) for k in ("true", "tilted",
                                                                    "independent"))
    assert plain < 0.7 * true  # independent cells: a much easier round than the maps'
    assert tilted > plain + 10
    assert tilted > 0.7 * true


def test_every_tilted_world_agrees_with_what_the_robot_knows() -> None:
    grid = load_maps()["MAP7"]
    game = Game(grid)
    rng = random.Random(2)
    state = game.initial_state()
    for move in (1, 1, 2, 2, 1, 2):
        state = game.step(state, move, 0)[0]
    known = RobotKnowledge(state.robot_seen, state.revealed, game.robot_believed(state))
    sampler = TiltedSampler(grid.layout, MapPrior(), DistanceOracle(grid.layout), PAPER_TILT)
    worlds = [sampler.sample(known, rng) for _ in range(30)]
    assert all(sampler.consistent(w, known) for w in worlds)
    assert all(sampler._reachable(w) for w in worlds)
    assert sampler.accepted > 0


def test_fitting_returns_finite_parameters_and_a_log_per_round() -> None:
    library = load_maps()
    tilt, log = fit_tilt([library["MAP4"], library["MAP9"]], MapPrior(), rounds=3, chains=2,
                         steps_per_cell=2.0)
    assert len(log) == 3 and all("chain_detour=" in line for line in log)
    assert tilt.lam > 0 and all(math.isfinite(b) for b in tilt.pattern_log_weights)
    with pytest.raises(ValueError, match="finite"):
        MapTilt(float("nan"), (0.0,) * 4)


class Recording:
    """A planner that notes the value of each answer it chose by search, by turn."""

    name = "recording"

    def __init__(self, policy: PlannerPolicy) -> None:
        self.policy = policy
        self.turn = 0
        self.values: list[tuple[int, float]] = []

    def reset(self) -> None:
        self.policy.reset()

    def snapshot(self) -> dict[str, object]:
        return self.policy.snapshot()

    def restore(self, state: dict[str, object]) -> None:
        self.policy.restore(state)

    def describe(self) -> dict[str, object]:
        return {}

    def decide(self, view: RobotView, rng: random.Random) -> RobotDecision:
        decision = self.policy.decide(view, rng)
        planner = self.policy._planner
        if decision.info.get("searched") and planner is not None and planner.root.actions:
            self.values.append((self.turn, planner.root.actions[int(decision.action)].value))
        self.turn += 1
        return decision


def test_root_values_are_calibrated_on_a_small_seeded_set() -> None:
    """The planner's value of its chosen answer against the realised discounted return-to-go,
    pooled over seeded rounds: the independent-cell model with the expected walk was about
    26 points optimistic on the paper's maps; the shipped model must be within 8."""
    gaps: list[float] = []
    gamma = PlannerConfig().gamma
    for name in ("MAP4", "MAP7", "MAP10", "MAP13"):
        grid = load_maps()[name]
        for seed in range(2):
            robot = Recording(PlannerPolicy(bayes_pomcp(PlannerConfig(n_sims=60))))
            result = play_round(grid, StaticHuman(0.7, BetaSpec(75, 25)), robot,
                                RoundParams(), random.Random(seed * 1009 + 7))
            rewards = [step.outcome.reward.total for step in result.steps]
            for turn, value in robot.values:
                realised = sum(gamma ** k * r for k, r in enumerate(rewards[turn:]))
                gaps.append(value - realised)
    assert len(gaps) > 100
    assert abs(statistics.fmean(gaps)) < 8.0


def test_the_sampled_worlds_travel_in_the_snapshot_and_bad_ones_are_refused() -> None:
    from backend.domain.actions import HumanAction
    from backend.domain.views import robot_view

    grid = load_maps()["MAP5"]
    game = Game(grid)
    state = game.initial_state()
    first = PlannerPolicy(bayes_pomcp(PlannerConfig(n_sims=30)))
    first.decide(robot_view(game, state, HumanAction.MOVE_RIGHT), random.Random(1))
    snapshot = first.snapshot()
    assert len(snapshot["worlds"]) == first.config.n_worlds
    state = game.step(state, int(HumanAction.MOVE_RIGHT), 0)[0]
    view = robot_view(game, state, HumanAction.MOVE_DOWN)
    answers = []
    for _ in range(2):
        restored = PlannerPolicy(first.config)
        restored.restore(snapshot)
        answers.append(restored.decide(view, random.Random(2)).info["action_values"])
        kept = {tuple(w) for w in restored.snapshot()["worlds"]}
        # worlds that still agree with what the robot knows are kept, not redrawn
        assert kept & {tuple(w) for w in snapshot["worlds"]}
    assert answers[0] == answers[1]
    for bad in ([[1, 2]], [[-1, 0, 0]], [[True, 0, 0]], "worlds"):
        with pytest.raises(ValueError, match="worlds"):
            PlannerPolicy(first.config).restore({**snapshot, "worlds": bad})
    hole = grid.layout.holes & -grid.layout.holes  # a hole cannot be slippery
    broken = PlannerPolicy(first.config)
    broken.restore({**snapshot, "worlds": [[hole, 0, 0]]})
    with pytest.raises(ValueError, match="does not fit"):
        broken.decide(view, random.Random(2))
