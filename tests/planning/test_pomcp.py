"""The generic POMCP: UCB selection, backups, depth cut-off, time bound, tree reuse, particle
deprivation, determinism, configuration checks, root_min_visits and default_margin."""

from __future__ import annotations

import math
import random
from typing import ClassVar

import pytest

from backend.planning.pomcp import POMCP, ActionNode, HistoryNode, PlannerConfig, PlanningError
from tests.planning import tiger as T

# --- tiny models -----------------------------------------------------------------------


class Forever:
    """One state, one action, +1 every step, never terminal."""

    def actions(self, state: int) -> tuple[str, ...]:
        return ("stay",)

    def step(self, state: int, action: str, rng: random.Random) -> tuple[int, int, float, bool]:
        return state, 0, 1.0, False


class Chain:
    """A deterministic choice at the root, then one forced action per step.

    State (branch, t). The root chooses "L" or "R"; afterwards only "go" is legal. The
    branch's rewards are paid at t = 0..3 and the fourth step is terminal. "L" pays late and
    is worth more (with gamma 0.9): a planner that backs up correctly prefers it.
    """

    REWARDS: ClassVar[dict[str, tuple[float, ...]]] = {
        "L": (1.0, 0.0, 0.0, 5.0), "R": (2.0, 2.0, 0.0, 0.0)}

    def actions(self, state: tuple[str, int]) -> tuple[str, ...]:
        return ("L", "R") if state[1] == 0 else ("go",)

    def step(self, state: tuple[str, int], action: str,
             rng: random.Random) -> tuple[tuple[str, int], int, float, bool]:
        branch, t = state
        if t == 0:
            branch = action
        reward = self.REWARDS[branch][t]
        return (branch, t + 1), t + 1, reward, t + 1 == 4


def discounted(rewards: tuple[float, ...], gamma: float) -> float:
    return sum(r * gamma**i for i, r in enumerate(rewards))


class Bandit:
    """One step, deterministic rewards per action, then terminal."""

    def __init__(self, rewards: dict[int, float]) -> None:
        self.rewards = rewards

    def actions(self, state: int) -> tuple[int, ...]:
        return tuple(self.rewards)

    def step(self, state: int, action: int, rng: random.Random) -> tuple[int, int, float, bool]:
        return state, 0, self.rewards[action], True


class BanditWithDefault(Bandit):
    def default_action(self, state: int) -> int:
        return 0


def tiger_planner(n_sims: int = 500, seed: int = 0, horizon: int = 3,
                  **kw: object) -> POMCP:  # type: ignore[type-arg]
    cfg = PlannerConfig(n_sims=n_sims, gamma=1.0, max_depth=horizon, exploration=110.0,
                        seed=seed, **kw)  # type: ignore[arg-type]
    return POMCP(T.Tiger(horizon), cfg, T.particles(0.5))


def action_node(n: int, value: float) -> ActionNode:
    node = ActionNode()
    node.n, node.value = n, value
    return node


def ucb_score(node: ActionNode, parent_n: int, c: float) -> float:
    return node.value + c * math.sqrt(math.log(parent_n) / node.n)


# --- UCB -------------------------------------------------------------------------------

def hand_built_node() -> HistoryNode:
    node = HistoryNode()
    node.n = 30
    node.actions = {"a": action_node(10, 1.0), "b": action_node(15, 2.0),
                    "c": action_node(5, 0.5)}
    return node


# near the switch from "b" to "c" (c about 4.4) the choice tells the exact bonus apart from
# look-alikes: without the sqrt "c" wins already at c = 4, without the log at c = 3
@pytest.mark.parametrize(("c", "expected"), [(0.0, "b"), (2.0, "b"), (3.0, "b"), (4.0, "b"),
                                             (5.0, "c"), (20.0, "c")])
def test_ucb_picks_the_argmax_of_value_plus_bonus(c: float, expected: str) -> None:
    node = hand_built_node()
    assert node.actions is not None
    scores = {a: ucb_score(child, node.n, c) for a, child in node.actions.items()}
    assert max(scores, key=lambda a: scores[a]) == expected  # the hand computation
    planner = POMCP(Forever(), PlannerConfig(exploration=c), [0])
    action, chosen = planner._ucb(node, random.Random(0))
    assert action == expected
    assert chosen is node.actions[expected]


def test_ucb_tries_untried_actions_first() -> None:
    node = hand_built_node()
    assert node.actions is not None
    node.actions["d"] = ActionNode()
    planner = POMCP(Forever(), PlannerConfig(exploration=20.0), [0])
    assert planner._ucb(node, random.Random(0))[0] == "d"
    node.actions["e"] = ActionNode()
    picks = {planner._ucb(node, random.Random(seed))[0] for seed in range(40)}
    assert picks == {"d", "e"}  # a random choice among the untried ones, nothing else


def test_ucb_at_the_root_honours_root_min_visits() -> None:
    node = hand_built_node()
    planner = POMCP(Forever(), PlannerConfig(exploration=0.0, root_min_visits=12), [0])
    picks = {planner._ucb(node, random.Random(seed), True)[0] for seed in range(40)}
    assert picks == {"a", "c"}  # the actions with fewer than 12 visits
    assert planner._ucb(node, random.Random(0), False)[0] == "b"  # below the root: plain UCB


# --- backups and the depth cut-off -----------------------------------------------------

def test_value_backup_equals_the_exact_discounted_return() -> None:
    gamma = 0.9
    planner = POMCP(Chain(), PlannerConfig(n_sims=200, gamma=gamma, max_depth=10), [("", 0)])
    action, info = planner.plan()
    left = discounted(Chain.REWARDS["L"], gamma)  # 1 + 0.729 * 5 = 4.645
    right = discounted(Chain.REWARDS["R"], gamma)  # 2 + 1.8 = 3.8
    assert info.action_values["L"] == pytest.approx(left, rel=1e-12)
    assert info.action_values["R"] == pytest.approx(right, rel=1e-12)
    assert action == "L"
    # one level down, the value is the return from there
    root = planner.root
    assert root.actions is not None
    after_left = root.actions["L"].children[1]
    assert after_left.actions is not None
    assert after_left.actions["go"].value == pytest.approx(discounted((0.0, 0.0, 5.0), gamma))
    # every simulation visits the root once: the first expands it, the rest pick an action
    assert root.n == info.n_sims == 200
    assert sum(info.visit_counts.values()) == root.n - 1
    assert info.max_depth_reached == 3  # the chain is terminal after four steps


def test_depth_cut_off_from_gamma_and_epsilon() -> None:
    cfg = PlannerConfig(n_sims=100, gamma=0.5, epsilon=0.1)
    assert cfg.depth_limit == 3  # 0.5**3 = 0.125 >= 0.1 > 0.5**4
    _, info = POMCP(Forever(), cfg, [0]).plan()
    assert info.action_values["stay"] == 1 + 0.5 + 0.25 + 0.125  # exactly: binary fractions
    assert info.max_depth_reached == 3
    # an explicit max_depth overrides the epsilon cut
    deeper = PlannerConfig(n_sims=100, gamma=0.5, epsilon=0.1, max_depth=5)
    assert deeper.depth_limit == 5
    _, info = POMCP(Forever(), deeper, [0]).plan()
    assert info.action_values["stay"] == sum(0.5**d for d in range(6))


def test_default_depth_limit() -> None:
    assert PlannerConfig().depth_limit == 30  # gamma 0.99, epsilon 0.99**30


# --- the time bound --------------------------------------------------------------------

def test_time_bound_stops_the_search() -> None:
    planner = tiger_planner(n_sims=10**9, horizon=30, max_time_s=0.05)
    action, info = planner.plan()
    assert action in T.ACTIONS
    assert 1 <= info.n_sims < 10**9
    assert info.elapsed_s >= 0.05
    # n_sims may be left out entirely when a time bound is given
    timed = tiger_planner(n_sims=0, horizon=30, max_time_s=0.02)
    _, info = timed.plan()
    assert info.n_sims >= 1 and info.elapsed_s >= 0.02


# --- tree reuse ------------------------------------------------------------------------

def test_update_keeps_the_observed_subtree() -> None:
    planner = tiger_planner(n_sims=600)
    planner.plan()
    root = planner.root
    assert root.actions is not None
    child = root.actions[T.LISTEN].children[T.HEAR_LEFT]
    n_before, actions_before = child.n, child.actions
    assert actions_before is not None
    stats_before = {a: (node.n, node.value) for a, node in actions_before.items()}
    particles_before = list(child.particles)
    assert len(particles_before) >= planner.config.min_particles
    planner.update(T.LISTEN, T.HEAR_LEFT, random.Random(1))
    assert planner.root is child
    assert planner.root.n == n_before
    assert planner.root.actions is actions_before
    assert {a: (node.n, node.value) for a, node in actions_before.items()} == stats_before
    assert planner.root.particles == particles_before
    assert not planner.last_update_deprived
    # planning again adds to the kept statistics
    _, info = planner.plan(random.Random(2))
    assert planner.root.n == n_before + info.n_sims


def test_update_without_keeping_the_subtree_starts_a_fresh_node() -> None:
    planner = tiger_planner(n_sims=600)
    planner.plan()
    assert planner.root.actions is not None
    child = planner.root.actions[T.LISTEN].children[T.HEAR_LEFT]
    planner.update(T.LISTEN, T.HEAR_LEFT, random.Random(1), keep_subtree=False)
    fresh = planner.root
    assert fresh is not child
    assert fresh.n == 0 and fresh.actions is None
    # reinvigorated from the old root: exactly min_particles, all one step later
    assert len(fresh.particles) == planner.config.min_particles
    assert all(t == 1 for _, t in fresh.particles)


def test_update_tops_up_a_thin_belief() -> None:
    planner = tiger_planner(n_sims=12)  # too few simulations to leave 20 particles anywhere
    planner.plan()
    assert planner.root.actions is not None
    child = planner.root.actions[T.LISTEN].children.get(T.HEAR_LEFT)
    had = list(child.particles) if child is not None else []
    assert len(had) < planner.config.min_particles
    planner.update(T.LISTEN, T.HEAR_LEFT, random.Random(3))
    assert len(planner.root.particles) == planner.config.min_particles
    assert planner.root.particles[:len(had)] == had  # the simulated ones are kept
    # rejection sampling conditions on hearing left: mostly tiger-left particles
    more = tiger_planner(n_sims=12, min_particles=400)
    more.plan()
    more.update(T.LISTEN, T.HEAR_LEFT, random.Random(4))
    lefts = sum(side == T.LEFT for side, _ in more.root.particles)
    assert len(more.root.particles) == 400
    assert abs(lefts / 400 - 0.85) < 0.08


def test_update_with_particles_replaces_the_belief() -> None:
    planner = tiger_planner(n_sims=600)
    planner.plan()
    assert planner.root.actions is not None
    child = planner.root.actions[T.LISTEN].children[T.HEAR_RIGHT]
    n_before = child.n
    exact = T.particles(0.15, n=200, t=1)
    planner.update(T.LISTEN, T.HEAR_RIGHT, random.Random(1), particles=exact)
    assert planner.root is child and planner.root.n == n_before  # statistics kept
    assert planner.root.particles == exact
    assert planner.root.particles is not exact  # a copy: the caller's list is not aliased
    # the same with a fresh node
    other = tiger_planner(n_sims=600)
    other.plan()
    other.update(T.LISTEN, T.HEAR_RIGHT, random.Random(1), particles=exact, keep_subtree=False)
    assert other.root.n == 0 and other.root.particles == exact


# --- particle deprivation --------------------------------------------------------------

def test_an_impossible_observation_does_not_break_the_planner() -> None:
    planner = tiger_planner(n_sims=300)
    planner.plan()
    planner.update(T.LISTEN, "a roar never heard", random.Random(1))
    assert planner.last_update_deprived
    assert planner.root.particles  # the prior moved one step
    assert all(t == 1 for _, t in planner.root.particles)
    action, info = planner.plan(random.Random(2))
    assert action in T.ACTIONS and info.n_sims == 300
    # a consistent update clears the flag again
    planner.update(action, T.RESET if action != T.LISTEN else T.HEAR_LEFT, random.Random(3))
    assert not planner.last_update_deprived


def test_update_before_any_planning() -> None:
    planner = tiger_planner(n_sims=100)
    planner.update(T.LISTEN, T.HEAR_LEFT, random.Random(0))  # the root was never expanded
    assert len(planner.root.particles) == planner.config.min_particles
    assert not planner.last_update_deprived
    assert planner.plan()[0] in T.ACTIONS


def test_planning_from_an_empty_belief_raises() -> None:
    with pytest.raises(PlanningError):
        POMCP(T.Tiger(3), PlannerConfig(n_sims=10, gamma=1.0, max_depth=3), []).plan()


# --- determinism -----------------------------------------------------------------------

def snapshot(planner: POMCP) -> tuple[object, ...]:  # type: ignore[type-arg]
    action, info = planner.plan()
    return (action, info.n_sims, info.action_values, info.visit_counts,
            info.max_depth_reached, info.root_particles)


def test_same_seed_same_search() -> None:
    first = snapshot(tiger_planner(n_sims=400, seed=7))
    again = snapshot(tiger_planner(n_sims=400, seed=7))
    assert first == again
    # an explicit generator with the same seed is just as reproducible
    a = tiger_planner(n_sims=400).plan(random.Random(11))
    b = tiger_planner(n_sims=400).plan(random.Random(11))
    assert a[0] == b[0] and a[1].action_values == b[1].action_values
    assert a[1].visit_counts == b[1].visit_counts


def test_different_seeds_can_differ() -> None:
    base = snapshot(tiger_planner(n_sims=400, seed=0))
    others = [snapshot(tiger_planner(n_sims=400, seed=s)) for s in range(1, 6)]
    assert any(o[2] != base[2] for o in others)


# --- configuration ---------------------------------------------------------------------

@pytest.mark.parametrize("kwargs", [
    {"n_sims": 0},
    {"n_sims": -5},
    {"max_time_s": 0.0},
    {"max_time_s": -1.0},
    {"gamma": 0.0},
    {"gamma": -0.5},
    {"gamma": 1.5},
    {"gamma": float("nan")},
    {"gamma": 1.0},  # without max_depth the search would never stop
    {"epsilon": 0.0},
    {"epsilon": 1.0},
    {"epsilon": float("nan")},
    {"max_depth": 0},
    {"max_depth": -3, "gamma": 1.0},
    {"exploration": -1.0},
    {"exploration_scale": "log"},
    {"backup": "max"},
    {"max_node_particles": 0},
    {"min_particles": -1},
    {"n_sims": 0, "max_time_s": float("nan")},  # would never stop: NaN is no time bound
])
def test_invalid_configs_raise(kwargs: dict[str, object]) -> None:
    with pytest.raises(PlanningError):
        PlannerConfig(**kwargs)  # type: ignore[arg-type]


@pytest.mark.parametrize("kwargs", [
    {},
    {"n_sims": 0, "max_time_s": 0.1},
    {"gamma": 1.0, "max_depth": 5},
    {"epsilon": 1.0, "max_depth": 5},
    {"exploration": 0.0},
    {"exploration": 1.0, "exploration_scale": "range", "backup": "bellman"},
    {"min_particles": 0},
])
def test_valid_configs(kwargs: dict[str, object]) -> None:
    cfg = PlannerConfig(**kwargs)  # type: ignore[arg-type]
    assert cfg.depth_limit >= 1


# --- root_min_visits and the preferred-action prior --------------------------------------------

def test_root_min_visits_forces_every_root_action() -> None:
    model = Bandit({0: 1.0, 1: 0.0, 2: 0.0})
    greedy = PlannerConfig(n_sims=100, exploration=0.0)
    _, info = POMCP(model, greedy, [0]).plan()
    assert info.visit_counts == {0: 97, 1: 1, 2: 1}  # c = 0: once each, then exploit
    forced = PlannerConfig(n_sims=100, exploration=0.0, root_min_visits=10)
    action, info = POMCP(model, forced, [0]).plan()
    assert min(info.visit_counts.values()) >= 10
    assert info.visit_counts[1] == info.visit_counts[2] == 10
    assert action == 0


class NoisyPreferred:
    """One step: action 0 (the preferred one) pays N(0, sd), action 1 pays N(lead, sd)."""

    def __init__(self, lead: float, sd: float = 10.0) -> None:
        self.lead, self.sd = lead, sd

    def actions(self, state: int) -> tuple[int, ...]:
        return (0, 1)

    def preferred_actions(self, state: int) -> tuple[int, ...]:
        return (0,)

    def step(self, state: int, action: int, rng: random.Random) -> tuple[int, int, float, bool]:
        return state, 0, rng.gauss(self.lead if action else 0.0, self.sd), True


def _picks_better(lead: float, sims: int, visits: int, seeds: int = 100) -> int:
    config = PlannerConfig(n_sims=sims, max_depth=1, gamma=1.0, exploration=5.0,
                           preferred_visits=visits, preferred_value=0.0, final="visits")
    return sum(POMCP(NoisyPreferred(lead), config, [0]).plan(random.Random(seed))[0]
               for seed in range(seeds))


def test_the_preferred_action_is_a_prior_that_more_search_overrules() -> None:
    # a lead of 3 points under noise of 10: at a small budget the prior (40 pretend visits at
    # the preferred action) mostly keeps it; with more simulations the search's own estimate
    # takes over and the better action wins nearly always
    few, more, many = (_picks_better(3.0, n, 40) for n in (30, 300, 3000))
    assert few < 30
    assert few < more <= many
    assert many > 80
    # with no prior the same small search already picks the better arm more often than not
    assert _picks_better(3.0, 30, 0) > 50


def test_preferred_visits_count_as_visits_at_the_root() -> None:
    config = PlannerConfig(n_sims=10, max_depth=1, gamma=1.0, exploration=0.0,
                           preferred_visits=7, preferred_value=5.0)
    _, info = POMCP(NoisyPreferred(0.0, sd=0.0), config, [0]).plan(random.Random(1))
    assert info.visit_counts[0] >= 7
    # a value equal to the prior's: the pretend visits' mean stays at the prior
    assert info.action_values[0] < 5.0 or info.visit_counts[0] == 7


def test_preferred_visits_are_validated() -> None:
    with pytest.raises(PlanningError, match="preferred_visits"):
        PlannerConfig(preferred_visits=-1)
    with pytest.raises(PlanningError, match="preferred_value"):
        PlannerConfig(preferred_value=float("nan"))
    with pytest.raises(PlanningError, match="final"):
        PlannerConfig(final="best")  # type: ignore[arg-type]
