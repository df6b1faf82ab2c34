"""Bayes-POMCP's compliance belief, the planner policies' belief handling and the team model."""

from __future__ import annotations

import copy
import random
from collections import Counter
from collections.abc import Callable, Iterator

import pytest

from backend.domain import (
    Direction,
    Game,
    HumanAction,
    HumanResponse,
    RobotAction,
    RoundParams,
    WorldState,
    classify_response,
    resolve_turn,
    robot_view,
)
from backend.episodes.runner import play_round
from backend.humans import StaticHuman
from backend.map_library import load_maps
from backend.planning.compliance import ComplianceBelief
from backend.planning.pomcp import HistoryNode, PlannerConfig
from backend.planning.team_model import (
    HumanSimConfig,
    TeamModel,
    TeamState,
    observation,
    observed_human,
)
from backend.policies.planner import (
    PlannerPolicy,
    PlannerPolicyConfig,
    adversarial_bayes_pomcp,
    bayes_pomcp,
    pomcp,
)
from tests.gridmaker import make_grid

COMPLIED, OPPOSED, DETECTED = HumanResponse.COMPLIED, HumanResponse.OPPOSED, HumanResponse.DETECTED
INTERRUPT, TAKE_CONTROL = int(RobotAction.INTERRUPT), int(RobotAction.TAKE_CONTROL)
INTERRUPT_EXPLAIN = int(RobotAction.INTERRUPT_EXPLAIN)
TAKE_CONTROL_EXPLAIN = int(RobotAction.TAKE_CONTROL_EXPLAIN)
UP, RIGHT, DOWN, LEFT = (HumanAction.move(d) for d in Direction)
TERRAIN = ["BFFF", "FHSF", "FFFF", "SFHG"]

# 4 complied and 5 refusals (3 opposed, 2 detected) to INTERRUPT; 2 complied, 1 opposed and
# 1 detected to TAKE_CONTROL_EXPLAIN; interleaved
RESPONSES = [
    (INTERRUPT, COMPLIED), (INTERRUPT, OPPOSED), (TAKE_CONTROL_EXPLAIN, COMPLIED),
    (INTERRUPT, DETECTED), (INTERRUPT, COMPLIED), (INTERRUPT, OPPOSED),
    (TAKE_CONTROL_EXPLAIN, DETECTED), (INTERRUPT, OPPOSED), (INTERRUPT, COMPLIED),
    (TAKE_CONTROL_EXPLAIN, COMPLIED), (INTERRUPT, DETECTED), (INTERRUPT, COMPLIED),
    (TAKE_CONTROL_EXPLAIN, OPPOSED),
]


# --- ComplianceBelief ------------------------------------------------------------------

def test_beta_counts_are_prior_plus_observed() -> None:
    belief = ComplianceBelief.uniform(1000)
    rng = random.Random(0)
    for action, response in RESPONSES:
        belief = belief.update(action, response, rng)
    assert len(belief.particles) == 1000
    # blocks: interrupt, take-control, interrupt+explain, take-control+explain
    expected = (1 + 4, 1 + 5, 1, 1, 1, 1, 1 + 2, 1 + 2)
    assert set(belief.particles) == {expected}
    assert belief.mean_compliance(INTERRUPT) == pytest.approx(5 / 11)
    assert belief.mean_compliance(TAKE_CONTROL_EXPLAIN) == pytest.approx(3 / 6)
    assert belief.mean_compliance(TAKE_CONTROL) == 0.5
    assert belief.summary()["counts"] == list(expected)


def test_dirichlet_counts_per_category() -> None:
    belief = ComplianceBelief.uniform(1000, categories=3)
    rng = random.Random(0)
    for action, response in RESPONSES:
        belief = belief.update(action, response, rng)
    assert len(belief.particles) == 1000
    # (complied, opposed, detected) per intervention type
    expected = (1 + 4, 1 + 3, 1 + 2) + (1, 1, 1) * 2 + (1 + 2, 1 + 1, 1 + 1)
    assert set(belief.particles) == {expected}
    assert belief.mean_compliance(INTERRUPT) == pytest.approx(5 / 12)
    assert belief.mean_compliance(TAKE_CONTROL_EXPLAIN) == pytest.approx(3 / 7)


def test_update_returns_a_new_belief() -> None:
    prior = ComplianceBelief.uniform(10)
    post = prior.update(INTERRUPT, COMPLIED, random.Random(0))
    assert prior == ComplianceBelief.uniform(10)  # untouched
    assert post != prior


def test_responses_without_evidence_are_rejected() -> None:
    belief = ComplianceBelief.uniform(10)
    with pytest.raises(ValueError):
        belief.update(INTERRUPT, HumanResponse.NO_INTERVENTION, random.Random(0))
    with pytest.raises(ValueError):
        belief.update(int(RobotAction.NO_ASSIST), COMPLIED, random.Random(0))
    with pytest.raises(ValueError):
        ComplianceBelief.uniform(10, categories=4)
    with pytest.raises(ValueError):
        ComplianceBelief.from_particles([(1, 1)])  # needs 2 counts for each of 4 types


COMPLIANT = (9, 1) + (1, 1) * 3  # Beta(9, 1) for interrupts
DEFIANT = (1, 9) + (1, 1) * 3  # Beta(1, 9)


def mixture(n_each: int = 500) -> ComplianceBelief:
    return ComplianceBelief.from_particles([COMPLIANT] * n_each + [DEFIANT] * n_each)


def compliant_share(belief: ComplianceBelief) -> float:
    # the interrupt counts tell the kinds apart: the compliant kind started 9:1
    return sum(p[0] - p[1] > 0 for p in belief.particles) / len(belief.particles)


def test_mixture_mean_compliance() -> None:
    assert mixture().mean_compliance(INTERRUPT) == pytest.approx(0.5)
    skewed = ComplianceBelief.from_particles([COMPLIANT] * 3 + [DEFIANT])
    assert skewed.mean_compliance(INTERRUPT) == pytest.approx((3 * 0.9 + 0.1) / 4)
    assert skewed.mean_compliance(TAKE_CONTROL) == pytest.approx(0.5)


def test_mixture_is_reweighted_by_the_predictive_likelihood() -> None:
    # one complied response: P(compliant kind) = 0.5 * 0.9 / (0.5 * 0.9 + 0.5 * 0.1) = 0.9;
    # one refusal: 0.1. Averaged over 10 resamplings of 1000 particles (sd 0.003).
    complied = [compliant_share(mixture().update(INTERRUPT, COMPLIED, random.Random(s)))
                for s in range(10)]
    refused = [compliant_share(mixture().update(INTERRUPT, DETECTED, random.Random(s)))
               for s in range(10)]
    assert sum(complied) / 10 == pytest.approx(0.9, abs=0.015)
    assert sum(refused) / 10 == pytest.approx(0.1, abs=0.015)
    # evidence about another intervention type carries no information on the kind
    other = [compliant_share(mixture().update(TAKE_CONTROL, COMPLIED, random.Random(s)))
             for s in range(10)]
    assert sum(other) / 10 == pytest.approx(0.5, abs=0.025)


def test_mixture_concentrates_after_repeated_compliance() -> None:
    # six complied responses: posterior odds (9/15) : (1/5005), i.e. 99.97% compliant kind
    belief = mixture()
    rng = random.Random(5)
    for _ in range(6):
        belief = belief.update(INTERRUPT, COMPLIED, rng)
    assert len(belief.particles) == 1000
    assert compliant_share(belief) >= 0.99
    # each particle is its kind's prior plus the six observations
    assert set(belief.distinct) <= {(15, 1, *COMPLIANT[2:]), (7, 9, *DEFIANT[2:])}
    assert belief.mean_compliance(INTERRUPT) > 0.93


# --- through the real policy -----------------------------------------------------------

def scripted_game() -> Iterator[tuple[Game, WorldState, HumanAction, HumanResponse | None]]:
    """A scripted round on a 4x4 map: yields (game, state, proposal, expected response) turn
    by turn. The robot actions resolving each turn are the script's, not the policy's, so the
    evidence the policy sees is known in advance. The script intervenes right after an
    interruption, so the paper's intervention rules are off here."""
    game = Game(make_grid(TERRAIN), RoundParams(cede_after_interruption=False,
                                                cede_after_detection=False))
    s = game.initial_state()
    assert game.robot_direction(s) == Direction.RIGHT  # the script relies on it
    turns = [
        (RIGHT, None, INTERRUPT),
        (RIGHT, OPPOSED, INTERRUPT_EXPLAIN),  # repeats the interrupted move
        (DOWN, COMPLIED, INTERRUPT),  # another move
        (HumanAction.DETECT_RIGHT, DETECTED, int(RobotAction.NO_ASSIST)),
        (DOWN, None, TAKE_CONTROL_EXPLAIN),  # the robot moves right instead
        (LEFT, OPPOSED, TAKE_CONTROL),  # straight back; the robot moves right again
        (DOWN, COMPLIED, int(RobotAction.NO_ASSIST)),  # not back: complied (into the hole)
        (RIGHT, None, int(RobotAction.NO_ASSIST)),
    ]
    for proposal, response, robot in turns:
        yield game, s, proposal, response
        s = resolve_turn(game, s, proposal, robot).after
        assert not s.done


def expected_counts(categories: int) -> list[tuple[int, ...]]:
    """Counts the policy must hold after each scripted decision (prior + observed)."""
    k = categories
    counts = [1] * (4 * k)
    history = []

    def add(action: int, category: int) -> None:
        counts[(action - 1) * k + category] += 1

    refused_detect = 2 if k == 3 else 1
    for step in range(8):
        if step == 1:
            add(INTERRUPT, 1)
        elif step == 2:
            add(INTERRUPT_EXPLAIN, 0)
        elif step == 3:
            add(INTERRUPT, refused_detect)
        elif step == 5:
            add(TAKE_CONTROL_EXPLAIN, 1)
        elif step == 6:
            add(TAKE_CONTROL, 0)
        history.append(tuple(counts))
    return history


def all_particles(node: HistoryNode) -> Iterator[TeamState]:
    yield from node.particles
    for anode in (node.actions or {}).values():
        for child in anode.children.values():
            yield from all_particles(child)


@pytest.mark.parametrize("factory", [bayes_pomcp, adversarial_bayes_pomcp])
@pytest.mark.parametrize("categories", [2, 3])
def test_policy_belief_is_prior_plus_observed(factory: Callable[..., PlannerPolicyConfig],
                                              categories: int) -> None:
    cfg = factory(PlannerConfig(n_sims=20), human=HumanSimConfig(categories=categories))
    policy = PlannerPolicy(cfg)
    rng = random.Random(0)
    expected = expected_counts(categories)
    for i, (game, s, proposal, response) in enumerate(scripted_game()):
        view = robot_view(game, s, proposal)
        assert view.response == (response or HumanResponse.NO_INTERVENTION)  # the script
        before = policy.belief
        before_particles = tuple(before.particles)
        decision = policy.decide(view, rng)
        # the old belief object was not touched; the new one is prior + observed
        assert before.particles == before_particles
        if response is None:
            assert policy.belief is before
        assert set(policy.belief.particles) == {expected[i]}
        assert len(policy.belief.particles) == 1000
        assert decision.action in cfg.robot_actions
        if proposal.is_detect:
            assert decision.action == RobotAction.NO_ASSIST
        # the root of the search holds exactly the belief, and planning leaves it alone
        planner = policy._planner
        assert planner is not None
        root = list(planner.root.particles)
        assert {p.counts for p in root} == {expected[i]}
        assert all(p.world == s and p.human == int(proposal) for p in root)
        planner.plan(random.Random(i))
        assert planner.root.particles == root
        assert set(policy.belief.particles) == {expected[i]}


def test_pomcp_factory_never_changes_the_belief() -> None:
    policy = PlannerPolicy(pomcp(PlannerConfig(n_sims=20)))
    prior = ComplianceBelief.uniform(1000)
    rng = random.Random(0)
    for game, s, proposal, _ in scripted_game():
        policy.decide(robot_view(game, s, proposal), rng)
        assert policy.belief == prior
        planner = policy._planner
        assert planner is not None
        # no human model: simulated responses never change counts anywhere in the tree
        assert {p.counts for p in all_particles(planner.root)} == {prior.particles[0]}


def test_posterior_learns_a_static_users_compliance() -> None:
    grid = load_maps()["MAP4"]
    human = StaticHuman(psi=0.7, compliance=0.2, explanation_bonus=0.0)
    total_complied = total_responses = 0
    seed = 0
    # rounds until about 100 responses are pooled (since humans no longer fall into the
    # same cell again and again, one round holds anywhere from one to fifty)
    while total_responses < 100 and seed < 60:
        # no search prior: 20 simulations must reach the interruptions whose answers it learns
        policy = PlannerPolicy(bayes_pomcp(PlannerConfig(n_sims=20), robot_actions=(0, 1),
                                           preferred_visits=0))
        result = play_round(grid, human, policy, RoundParams(max_steps=300),
                            random.Random(seed))
        seed += 1
        assert {r.outcome.effective_robot_action for r in result.steps} <= {
            RobotAction.NO_ASSIST, RobotAction.INTERRUPT}
        responses = [r.outcome.response for r in result.steps
                     if r.outcome.response is not HumanResponse.NO_INTERVENTION]
        complied = sum(r is COMPLIED for r in responses)
        # the belief saw every response: Beta(1 + complied, 1 + refused) for interrupts
        counts = policy.belief.particles[0]
        assert counts == (1 + complied, 1 + len(responses) - complied) + (1, 1) * 3
        total_complied += complied
        total_responses += len(responses)
    # pooled, the observed compliance is the user's 0.2, within 3 binomial standard errors
    assert total_responses >= 100
    share = total_complied / total_responses
    assert abs(share - 0.2) < 3 * (0.2 * 0.8 / total_responses) ** 0.5


# --- the team model --------------------------------------------------------------------

def response_category(world: WorldState, human: int, categories: int) -> int:
    response = classify_response(world.prev_robot, world.prev_human, world.prev_robot_dir,
                                 human)
    if response is COMPLIED:
        return 0
    return 2 if categories == 3 and response is DETECTED else 1


def random_walks(model: TeamModel, seed: int, episodes: int = 25,
                 ) -> Iterator[tuple[TeamState, int, tuple[TeamState, int, float, bool]]]:
    """(state, robot action, step result) along random trajectories through the model,
    checking on the way that ``step`` leaves its input state as it was."""
    rng = random.Random(seed)
    game = model.game
    k = model.sim.categories
    for _ in range(episodes):
        world = game.initial_state()
        legal = game.legal_human_actions(world)
        state = TeamState(world, int(legal[rng.randrange(len(legal))]), (1,) * (4 * k))
        while True:
            options = model.actions(state)
            action = options[rng.randrange(len(options))]
            before = copy.deepcopy(state)
            result = model.step(state, action, rng)
            assert state == before  # step never mutates its input
            yield state, action, result
            if result[3]:
                break
            state = result[0]


SIMS = [
    HumanSimConfig(),
    HumanSimConfig(categories=3),
    HumanSimConfig(epsilon=0.0, detect_share=1.0),
    HumanSimConfig(random_walk=True),
    HumanSimConfig(learn_compliance=False),
]
PARAMS = [RoundParams(max_steps=30), RoundParams(max_steps=25, sensor_limit=2)]
# On the second map the robot misses the slippery cell next to the start: its take-control
# walks into it, the team restarts at the start, and moving back is off the map.
GRIDS = {"4x4": make_grid(TERRAIN), "trap": make_grid(["BSG", "FFF"], robot_errors=[(0, 1)])}


@pytest.mark.parametrize("sim", SIMS)
@pytest.mark.parametrize("params", PARAMS)
@pytest.mark.parametrize("grid", GRIDS)
def test_team_model_step(sim: HumanSimConfig, params: RoundParams, grid: str) -> None:
    game = Game(GRIDS[grid], params)
    model = TeamModel(game, sim)
    k = sim.categories
    seen: Counter[str] = Counter()
    episodes = 60 if grid == "trap" else 25
    for state, _, (nxt, obs, _, terminal) in random_walks(model, seed=k, episodes=episodes):
        if state.human >= 4:  # the rules allow no intervention on a detection
            assert model.actions(state) == (int(RobotAction.NO_ASSIST),)
            seen["after a detection"] += 1
        if terminal:
            assert nxt.world.done and nxt.human == -1 and nxt.counts == state.counts
            seen["terminal"] += 1
            continue
        # the sampled human action is legal in the game, and it is the observation
        assert nxt.human in {int(a) for a in game.legal_human_actions(nxt.world)}
        assert observed_human(obs) == nxt.human
        assert obs == observation(game, nxt.world, nxt.human)
        effective = nxt.world.prev_robot
        if effective == RobotAction.NO_ASSIST or not sim.learn_compliance:
            assert nxt.counts == state.counts
            seen["unchanged"] += 1
            continue
        world = nxt.world
        if world.prev_fell and world.prev_robot_dir >= 0:
            back = (world.prev_robot_dir + 2) % 4
            if game.layout.step_table[world.pos][back] < 0:
                seen["no way back"] += 1
        # a response to an intervention: exactly one more count, where the rules classify it
        assert sum(nxt.counts) == sum(state.counts) + 1
        diff = [i for i, (a, b) in enumerate(zip(state.counts, nxt.counts, strict=True))
                if a != b]
        category = response_category(nxt.world, nxt.human, k)
        assert diff == [(effective - 1) * k + category]
        seen[f"category {category}"] += 1
    # the walks exercised every branch
    assert seen["terminal"] == episodes
    assert seen["unchanged"] > 0 and seen["after a detection"] > 0
    if sim.learn_compliance:
        assert seen["category 0"] > 0 and seen["category 1"] > 0
        if grid == "trap":
            assert seen["no way back"] > 0


def test_team_model_step_is_reproducible() -> None:
    game = Game(make_grid(TERRAIN), RoundParams(max_steps=30))
    model = TeamModel(game)
    for state, action, result in random_walks(model, seed=9, episodes=5):
        rng_a, rng_b = random.Random(42), random.Random(42)
        assert model.step(state, action, rng_a) == model.step(state, action, rng_b)
        assert result[0].world.steps >= state.world.steps


def test_adversarial_rewards_are_negated() -> None:
    game = Game(make_grid(TERRAIN), RoundParams(max_steps=30))
    normal, adversarial = TeamModel(game), TeamModel(game, sign=-1.0)
    assert adversarial_bayes_pomcp().sign == -1.0
    rewards = []
    for seed, (state, action, (nxt, _, reward, terminal)) in enumerate(
            random_walks(normal, seed=3)):
        same = normal.step(state, action, random.Random(seed))
        adv = adversarial.step(state, action, random.Random(seed))
        assert adv[0] == same[0] and adv[1] == same[1] and adv[3] == same[3]
        assert adv[2] == -same[2]
        rewards.append(reward)
        if not terminal:
            ret = normal.rollout(nxt, random.Random(seed), 1, 30, 0.99)
            assert adversarial.rollout(nxt, random.Random(seed), 1, 30, 0.99) == -ret
    assert any(r != 0 for r in rewards)


@pytest.mark.parametrize(("sim", "counts", "expected"), [
    (HumanSimConfig(), (8, 2), (0.8, 0.2)),
    (HumanSimConfig(categories=3), (2, 1, 1), (0.5, 0.25, 0.25)),
    (HumanSimConfig(learn_compliance=False), (8, 2), (0.5, 0.5)),
])
def test_simulated_human_complies_with_the_predictive_probability(
        sim: HumanSimConfig, counts: tuple[int, ...], expected: tuple[float, ...]) -> None:
    game = Game(make_grid(TERRAIN))
    # the robot interrupted a move right at the start; the human now responds
    world = resolve_turn(game, game.initial_state(), RIGHT, INTERRUPT).after
    model = TeamModel(game, sim)
    k = sim.categories
    prior = counts + (1,) * (3 * k)
    rng = random.Random(4)
    n = 4000
    tally: Counter[int] = Counter()
    for _ in range(n):
        human, after = model.sample_human(world, prior, rng)
        category = response_category(world, human, k)
        tally[category] += 1
        if sim.learn_compliance:
            assert after[category] == prior[category] + 1
        else:
            assert after == prior
    for category, p in enumerate(expected):
        assert abs(tally[category] / n - p) < 4 * (p * (1 - p) / n) ** 0.5, tally
