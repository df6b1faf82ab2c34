"""The robot's belief about the map: the perception prior, the world sampler, and planning on
sampled worlds (root values that see a hole or a detour)."""

from __future__ import annotations

import random

import pytest

from backend.domain import Game, HumanAction, RobotAction, RoundParams, robot_view
from backend.domain.grid import cells_of
from backend.domain.paths import UNREACHABLE, DistanceOracle
from backend.map_library import load_maps
from backend.planning.pomcp import PlannerConfig
from backend.planning.worlds import (
    MapPrior,
    PerceptionModel,
    RobotKnowledge,
    WorldSampler,
    derive_prior,
)
from backend.policies.planner import PlannerPolicy, bayes_pomcp, oracle
from tests.gridmaker import make_grid


def test_the_default_prior_is_what_the_papers_study_maps_show() -> None:
    maps = load_maps()
    derived = derive_prior(maps[f"MAP{i}"] for i in range(1, 14))
    default = MapPrior()
    assert derived.slippery_rate == pytest.approx(default.slippery_rate, abs=1e-3)
    for name in ("robot", "human_fog", "human_clear"):
        got, want = getattr(derived, name), getattr(default, name)
        assert got.false_positive == pytest.approx(want.false_positive, abs=1e-3), name
        assert got.false_negative == pytest.approx(want.false_negative, abs=1e-3), name


def test_bad_perception_models_are_refused() -> None:
    with pytest.raises(ValueError, match="false_positive"):
        PerceptionModel(1.0, 0.1)
    with pytest.raises(ValueError, match="below 1"):
        PerceptionModel(0.6, 0.5)
    with pytest.raises(ValueError, match="slippery_rate"):
        MapPrior(slippery_rate=0.0)


def knowledge_after_moves(grid_name: str, moves: list[int]) -> tuple[Game, RobotKnowledge]:
    grid = load_maps()[grid_name]
    game = Game(grid)
    s = game.initial_state()
    for move in moves:
        s = game.step(s, move, 0)[0]
    return game, RobotKnowledge(seen=s.robot_seen, revealed=s.revealed,
                                believed_slippery=game.robot_believed(s))


def test_sampled_worlds_keep_what_the_robot_knows_and_reach_the_goal() -> None:
    game, known = knowledge_after_moves("MAP4", [1, 1, 1, 1, 1])
    lay = game.layout
    oracle_ = DistanceOracle(lay)
    sampler = WorldSampler(lay, MapPrior(), oracle_)
    rng = random.Random(3)
    unrevealed_seen = known.seen & ~known.revealed
    slippery_counts = [0] * lay.size
    n = 400
    for _ in range(n):
        world = sampler.sample(known, rng)
        assert sampler.consistent(world, known)
        # revealed cells are exact, the robot's readings of seen cells are kept
        assert (world.slippery ^ known.believed_slippery) & known.revealed == 0
        assert (world.robot_perceived_slippery ^ known.believed_slippery) & unrevealed_seen == 0
        assert oracle_.distances(lay.holes | world.slippery)[lay.start] < UNREACHABLE
        for cell in cells_of(world.slippery):
            slippery_counts[cell] += 1
    # a seen cell read as slippery is slippery in about 70 % of worlds, one read as safe in
    # about 5 %, as Bayes' rule on the prior says (the reachability condition shifts little)
    prior = MapPrior()
    read_slippery = [c for c in cells_of(unrevealed_seen & known.believed_slippery)]
    read_safe = [c for c in cells_of(unrevealed_seen & ~known.believed_slippery)]
    assert read_slippery and read_safe
    share_slippery = sum(slippery_counts[c] for c in read_slippery) / (n * len(read_slippery))
    share_safe = sum(slippery_counts[c] for c in read_safe) / (n * len(read_safe))
    assert share_slippery == pytest.approx(prior.p_slippery(True), abs=0.1)
    assert share_safe == pytest.approx(prior.p_slippery(False), abs=0.04)
    assert share_slippery > 0.5 > 0.1 > share_safe


def test_a_world_stops_being_consistent_when_a_reading_disagrees() -> None:
    game, known = knowledge_after_moves("MAP4", [1])
    sampler = WorldSampler(game.layout, MapPrior(), DistanceOracle(game.layout))
    world = sampler.sample(known, random.Random(0))
    cell = next(iter(cells_of(known.seen & ~known.revealed)))
    flipped = RobotKnowledge(known.seen, known.revealed, known.believed_slippery ^ (1 << cell))
    assert sampler.consistent(world, known)
    assert not sampler.consistent(world, flipped)


OPEN = ["BFFFF", "FFFFF", "FFHFF", "FFFFG"]


def decide(policy: PlannerPolicy, game: Game, moves: list[tuple[int, int]],
           proposal: HumanAction) -> dict[str, float]:
    s = game.initial_state()
    for human, robot in moves:
        s = game.step(s, human, robot)[0]
    decision = policy.decide(robot_view(game, s, proposal), random.Random(1))
    assert decision.info["world_model"] == policy.config.world_model
    values = dict(decision.info["action_values"])
    values["chosen"] = float(decision.action)
    return values


def test_the_planner_stops_a_move_into_a_visible_hole() -> None:
    game = Game(make_grid(OPEN), RoundParams(max_steps=40))
    policy = PlannerPolicy(bayes_pomcp(PlannerConfig(n_sims=300)))
    # from (1, 2), moving down enters the hole at (2, 2)
    values = decide(policy, game, [(1, 0), (1, 0), (2, 0)], HumanAction.MOVE_DOWN)
    assert RobotAction(int(values.pop("chosen"))).intervenes
    best_intervention = max(v for k, v in values.items() if k != "no_assist")
    assert best_intervention - values["no_assist"] > 5.0  # a fall costs 10 and a restart


def test_the_planner_takes_control_on_a_long_detour_and_lets_a_good_move_through() -> None:
    game = Game(make_grid(OPEN), RoundParams(max_steps=40))
    policy = PlannerPolicy(bayes_pomcp(PlannerConfig(n_sims=1000)))
    # at (0, 3) a move left walks away from the goal; down is on the way. Stepping in (taking
    # control, or stopping the move so that a complying human goes down) saves moves, less
    # what a human who may undo it costs: about a point, which 1000 simulations resolve
    away = decide(policy, game, [(1, 0), (1, 0), (1, 0)], HumanAction.MOVE_LEFT)
    assert RobotAction(int(away.pop("chosen"))).intervenes
    assert max(v for k, v in away.items() if k != "no_assist") > away["no_assist"]
    policy.reset()
    toward = decide(policy, game, [(1, 0), (1, 0), (1, 0)], HumanAction.MOVE_DOWN)
    assert RobotAction(int(toward.pop("chosen"))) is RobotAction.NO_ASSIST


def test_the_belief_model_samples_several_worlds_and_the_oracle_one() -> None:
    grid = load_maps()["MAP4"]
    game = Game(grid)
    s = game.initial_state()
    view = robot_view(game, s, HumanAction.MOVE_RIGHT)
    belief = PlannerPolicy(bayes_pomcp(PlannerConfig(n_sims=50), n_worlds=16, proposals_read=0))
    info = belief.decide(view, random.Random(0)).info
    assert info["worlds"] == 16 and info["world_model"] == "belief"
    assert belief.snapshot()["proposals"] == []  # proposals_read=0 keeps no memory of them
    assert belief._planner is not None
    worlds = {id(p.game) for p in belief._planner.root.particles}
    assert len(worlds) == 16
    upper = oracle(grid, (75, 25), PlannerConfig(n_sims=50))
    info = upper.decide(view, random.Random(0)).info
    assert info["worlds"] == 1 and info["world_model"] == "true_map"
    assert info["belief"]["mean_compliance"]["interrupt"] == pytest.approx(0.75)
    assert upper._planner is not None
    assert {p.game.grid for p in upper._planner.root.particles if p.game} == {grid}


def test_no_search_when_the_rules_forbid_an_intervention() -> None:
    game = Game(make_grid(OPEN))
    s = game.step(game.initial_state(), 1, int(RobotAction.INTERRUPT))[0]
    view = robot_view(game, s, HumanAction.MOVE_RIGHT)
    assert not view.can_intervene
    decision = PlannerPolicy(bayes_pomcp(PlannerConfig(n_sims=50))).decide(view,
                                                                           random.Random(0))
    assert decision.action is RobotAction.NO_ASSIST and decision.info["searched"] is False


def test_the_human_heading_for_a_cell_makes_worlds_where_it_is_safe_likelier() -> None:
    # at (0, 4) on MAP4 the robot reads (1, 4) below as slippery; the human proposes to go there
    grid = load_maps()["MAP4"]
    game = Game(grid)
    s = game.initial_state()
    for _ in range(4):
        s = game.step(s, 1, 0)[0]
    cell = game.layout.cell(1, 4)
    assert game.robot_believed(s) >> cell & 1
    view = robot_view(game, s, HumanAction.MOVE_DOWN)
    shares = {}
    for read in (0, 1):
        # independent cells, where the unweighted share is Bayes' rule on the reading alone
        policy = PlannerPolicy(bayes_pomcp(PlannerConfig(n_sims=20), n_worlds=300,
                                           proposals_read=read, map_tilt=None))
        policy.decide(view, random.Random(4))
        assert policy._planner is not None
        root = policy._planner.root.particles
        shares[read] = sum(bool(p.game and p.game.grid.slippery >> cell & 1)
                           for p in root) / len(root)
        # the memory of proposals is part of the snapshot, so a restored robot weighs alike
        restored = PlannerPolicy(policy.config)
        restored.restore(policy.snapshot())
        assert restored.snapshot() == policy.snapshot()
    assert shares[0] == pytest.approx(MapPrior().p_slippery(True), abs=0.1)
    assert shares[1] < shares[0] - 0.05


@pytest.mark.parametrize("floor", [0.0, -0.1, 1.5])
def test_a_proposal_floor_outside_zero_to_one_is_refused(floor: float) -> None:
    with pytest.raises(ValueError, match=r"proposal_floor must lie in \(0, 1\]"):
        bayes_pomcp(proposal_floor=floor)

