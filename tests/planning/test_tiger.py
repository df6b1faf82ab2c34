"""POMCP on the Tiger POMDP against exact finite-horizon value iteration (see tiger.py)."""

from __future__ import annotations

import math
import random
import statistics
from collections.abc import Iterator
from dataclasses import replace

import pytest

from backend.planning.pomcp import (
    POMCP,
    ActionNode,
    HistoryNode,
    PlannerConfig,
    StatsActionNode,
    StatsHistoryNode,
)
from tests.planning import tiger as T

# Tiger's rewards span 110 points: UCB's exploration constant must be of that order, or a
# single unlucky early rollout (e.g. -101 for listening) is never revisited.
EXPLORATION = 110.0


def tiger_config(horizon: int, n_sims: int, seed: int = 0) -> PlannerConfig:
    # depths 0..max_depth are simulated; the model's terminal flag ends every simulation
    # after the episode's H actions, so max_depth = H never cuts one short
    return PlannerConfig(n_sims=n_sims, gamma=1.0, max_depth=horizon,
                         exploration=EXPLORATION, seed=seed)


# --- the helper itself -----------------------------------------------------------------

def test_exact_value_one_step_by_hand() -> None:
    # one action left: listening is worth -1; opening is 10 * P(no tiger) - 100 * P(tiger)
    assert T.exact_value(0.5, 1) == pytest.approx(-1.0)
    assert T.optimal_action(0.5, 1) == T.LISTEN
    assert T.q_values(0.5, 1) == pytest.approx({T.LISTEN: -1.0, T.OPEN_LEFT: -45.0,
                                                T.OPEN_RIGHT: -45.0})
    assert T.exact_value(0.95, 1) == pytest.approx(0.95 * 10 - 0.05 * 100)  # 4.5
    assert T.optimal_action(0.95, 1) == T.OPEN_RIGHT
    assert T.exact_value(0.05, 1) == pytest.approx(4.5)
    assert T.optimal_action(0.05, 1) == T.OPEN_LEFT
    # at 0.85 opening is still worse than listening: 8.5 - 15 = -6.5 < -1
    assert T.exact_value(0.85, 1) == pytest.approx(-1.0)
    assert T.exact_value(0.5, 0) == 0.0


def test_exact_value_two_steps_by_hand() -> None:
    # uniform: one listen cannot make opening worth it, so listen twice
    assert T.exact_value(0.5, 2) == pytest.approx(-2.0)
    # b = 0.85: hear left w.p. 0.85*0.85 + 0.15*0.15 = 0.745, then open right for
    # 0.7225*10 - 0.0225*100 = 4.975; hear right (0.255) and listen again (-1)
    assert T.exact_value(0.85, 2) == pytest.approx(-1 + 4.975 - 0.255)  # 3.72
    # b = 0.95: listening first (-1 + 8.075 - 0.75 - 0.185 = 6.14) beats opening now and
    # listening after the reset (4.5 - 1 = 3.5)
    assert T.q_values(0.95, 2) == pytest.approx({T.LISTEN: 6.14, T.OPEN_LEFT: -95.5,
                                                 T.OPEN_RIGHT: 3.5})
    assert T.optimal_action(0.95, 2) == T.LISTEN
    # three steps: listen, listen, open if the two agreed
    assert T.exact_value(0.5, 3) == pytest.approx(-2 + 0.7225 * 10 - 0.0225 * 100 - 0.255)


def test_exact_value_is_symmetric() -> None:
    for steps in (1, 2, 3, 4):
        for b in (0.1, 0.3, 0.85, 0.97):
            assert T.exact_value(b, steps) == pytest.approx(T.exact_value(1 - b, steps))


def test_tiger_model_listens_with_the_stated_accuracy_and_resets() -> None:
    model = T.Tiger(horizon=3)
    rng = random.Random(1)
    n = 20_000
    heard_left = sum(model.step((T.LEFT, 0), T.LISTEN, rng)[1] == T.HEAR_LEFT for _ in range(n))
    assert abs(heard_left / n - 0.85) < 4 * math.sqrt(0.85 * 0.15 / n)
    nxt, _, reward, terminal = model.step((T.LEFT, 0), T.LISTEN, rng)
    assert (nxt, reward, terminal) == ((T.LEFT, 1), -1.0, False)
    assert model.step((T.LEFT, 2), T.OPEN_LEFT, rng)[1:] == (T.RESET, -100.0, True)
    assert model.step((T.LEFT, 1), T.OPEN_RIGHT, rng)[2] == 10.0
    sides = [model.step((T.LEFT, 0), T.OPEN_RIGHT, rng)[0][0] for _ in range(4000)]
    assert abs(sides.count(T.LEFT) / 4000 - 0.5) < 0.04


# --- the planner -----------------------------------------------------------------------

def test_pomcp_listens_at_a_uniform_belief() -> None:
    horizon = 3
    assert T.optimal_action(0.5, horizon) == T.LISTEN
    planner = POMCP(T.Tiger(horizon), tiger_config(horizon, 3000), T.particles(0.5))
    action, info = planner.plan()
    assert action == T.LISTEN
    assert info.n_sims == 3000
    assert info.visit_counts[T.LISTEN] > info.visit_counts[T.OPEN_LEFT]
    assert info.visit_counts[T.LISTEN] > info.visit_counts[T.OPEN_RIGHT]


def test_pomcp_opens_the_safe_door_when_confident() -> None:
    # 95% tiger-left with one action left: open right (4.5) beats listening (-1)
    horizon = 1
    assert T.optimal_action(0.95, horizon) == T.OPEN_RIGHT
    planner = POMCP(T.Tiger(horizon), tiger_config(horizon, 2000), T.particles(0.95))
    action, info = planner.plan()
    assert action == T.OPEN_RIGHT
    assert info.action_values[T.LISTEN] == -1.0  # deterministic: exactly the listening cost
    # the sample mean of open-right's reward (sd 0.218 * 110 = 24 per visit)
    n = info.visit_counts[T.OPEN_RIGHT]
    assert info.action_values[T.OPEN_RIGHT] == pytest.approx(4.5, abs=4 * 24 / math.sqrt(n))
    # mirrored belief: open left
    mirrored = POMCP(T.Tiger(horizon), tiger_config(horizon, 2000), T.particles(0.05))
    assert mirrored.plan()[0] == T.OPEN_LEFT


def run_online_episode(episode: int, horizon: int, n_sims: int) -> tuple[float, int, int]:
    """Plan, act in a true Tiger, update the tree with the real observation; returns the
    episode's return and (decisions matching the exact optimal action, decisions)."""
    env = random.Random(100_000 + episode)  # the world's randomness, apart from the planner's
    rng = random.Random(episode)
    model = T.Tiger(horizon)
    planner = POMCP(model, tiger_config(horizon, n_sims), T.particles(0.5))
    state = T.initial_state(env)
    belief = 0.5  # the exact belief, to judge each decision
    total, agreed, decisions = 0.0, 0, 0
    for t in range(horizon):
        action, _ = planner.plan(rng)
        decisions += 1
        agreed += action == T.optimal_action(belief, horizon - t)
        state, obs, reward, terminal = model.step(state, action, env)
        total += reward
        belief = 0.5 if obs == T.RESET else T.posterior(belief, obs == T.HEAR_LEFT)
        if terminal:
            break
        planner.update(action, obs, rng)
        assert not planner.last_update_deprived
    return total, agreed, decisions


def test_online_return_matches_exact_value() -> None:
    horizon, episodes = 3, 400
    results = [run_online_episode(ep, horizon, n_sims=600) for ep in range(episodes)]
    returns = [r for r, _, _ in results]
    mean = statistics.fmean(returns)
    se = statistics.stdev(returns) / math.sqrt(episodes)
    exact = T.exact_value(0.5, horizon)  # 2.72
    # The optimal policy's return has sd about 16.6 (mostly the 2.25% chance of -102), so the
    # standard error of 400 episodes is about 0.83; measured here, it must be in that range
    # or the tolerance below would mean nothing. Every simple deviation from the optimal
    # policy (never opening: -3; opening after one listen: -8.5; opening at an uninformed
    # last step: -8.5) lies more than 5 away.
    assert 0.5 < se < 1.2
    assert abs(mean - exact) < 3 * se, (mean, se, exact)
    # and decision by decision the planner chose the exact optimal action
    agreed = sum(a for _, a, _ in results)
    decisions = sum(d for _, _, d in results)
    assert decisions == episodes * horizon
    assert agreed >= 0.98 * decisions


# --- discounted Tiger (gamma 0.95) at horizons 3, 5 and 10 -------------------------------

def test_discounted_exact_values_by_hand() -> None:
    g = T.GAMMA
    assert T.exact_value(0.5, 1, gamma=g) == pytest.approx(-1.0)
    assert T.exact_value(0.5, 2, gamma=g) == pytest.approx(-1 - g)
    # listen, listen, then open if both agreed (both right 0.7225, both wrong 0.0225), else
    # listen (0.255)
    third = 0.7225 * 10 - 0.0225 * 100 - 0.255
    assert T.exact_value(0.5, 3, gamma=g) == pytest.approx(-1 - g + g**2 * third)  # 2.3098
    assert T.exact_value(0.5, 5, gamma=g) == pytest.approx(2.76310, abs=1e-5)
    assert T.exact_value(0.5, 10, gamma=g) == pytest.approx(6.69337, abs=1e-5)
    assert T.optimal_action(0.5, 10, gamma=g) == T.LISTEN


class RandomDoors:
    """A deliberately poor policy: listens with probability 0.7, else opens a random door, so
    every step's expected reward is 0.7 * -1 + 0.3 * -45 = -14.2 whatever the belief."""

    def __init__(self, rng: random.Random) -> None:
        self.rng = rng

    def act(self) -> int:
        u = self.rng.random()
        return T.LISTEN if u < 0.7 else T.OPEN_LEFT if u < 0.85 else T.OPEN_RIGHT

    def observe(self, action: int, observation: str) -> None:
        pass


class CountingListener:
    """Opens the quieter door once one side has been heard twice more than the other."""

    def __init__(self) -> None:
        self.lead = 0

    def act(self) -> int:
        if abs(self.lead) < 2:
            return T.LISTEN
        return T.OPEN_RIGHT if self.lead > 0 else T.OPEN_LEFT

    def observe(self, action: int, observation: str) -> None:
        self.lead = (0 if observation == T.RESET
                     else self.lead + (1 if observation == T.HEAR_LEFT else -1))


def mean_se(values: list[float]) -> tuple[float, float]:
    return statistics.fmean(values), statistics.stdev(values) / math.sqrt(len(values))


def test_regret_estimate_is_unbiased() -> None:
    # The performance-difference estimate (tiger.Episode) against a policy value known by
    # hand, and against the raw returns of a history-dependent policy.
    g, horizon, n = T.GAMMA, 5, 4000
    exact = -14.2 * sum(g**t for t in range(horizon))  # -64.25
    runs = [T.play(RandomDoors(random.Random(i)), horizon, g, random.Random(10**6 + i))
            for i in range(n)]
    raw_mean, raw_se = mean_se([r.raw for r in runs])
    est_mean, est_se = mean_se([r.estimate for r in runs])
    assert abs(raw_mean - exact) < 4 * raw_se, (raw_mean, raw_se, exact)
    assert abs(est_mean - exact) < 4 * est_se, (est_mean, est_se, exact)
    assert est_se < raw_se
    n = 20_000
    for horizon in (3, 10):
        runs = [T.play(CountingListener(), horizon, g, random.Random(i)) for i in range(n)]
        diffs = [r.raw - r.estimate for r in runs]
        diff, diff_se = mean_se(diffs)
        assert abs(diff) < 4 * diff_se, (horizon, diff, diff_se)
        # The exact conditional variances add up to the variance of raw - estimate. Its
        # sample value rests on the rare -100s (about n * 2 % of them at horizon 3): a
        # relative sd of about 1 / sqrt(400) = 5 %.
        exact_var = statistics.fmean(r.variance for r in runs)
        assert statistics.variance(diffs) == pytest.approx(exact_var, rel=0.15)
        # near-optimal in most beliefs, so its estimate hardly varies
        assert mean_se([r.estimate for r in runs])[1] < diff_se / 10


# Episodes per horizon: the regret estimate is exact given the planner's choices, so a few
# episodes pin the expected return down (bench/tiger.py plays more, on other seeds).
@pytest.mark.parametrize(("horizon", "episodes"), [(3, 40), (5, 30), (10, 10)])
def test_pomcp_solves_discounted_tiger(horizon: int, episodes: int) -> None:
    # budgets (tiger.BUDGETS): 600, 2,000 and 5,000 simulations per decision at horizons
    # 3, 5 and 10, tree reuse between decisions, rollouts that listen (tiger.ListeningTiger)
    ev = T.evaluate(horizon, T.BUDGETS[horizon], episodes)
    assert abs(ev.rel_err) <= 0.05, ev
    # the raw returns agree (a weak check: their sd is 15 to 25 per episode)
    assert abs(ev.raw_minus) <= 4 * ev.raw_minus_se, ev


def test_the_paper_settings_starve_at_horizon_5() -> None:
    # The issue: c fixed at the reward range, mean backups, uniformly random rollouts. After
    # a few unlucky rollouts "listen" is valued far below a door and never revisited.
    horizon = 5
    plain = PlannerConfig(n_sims=T.BUDGETS[horizon], gamma=T.GAMMA, max_depth=horizon,
                          exploration=EXPLORATION)
    ev = T.evaluate(horizon, T.BUDGETS[horizon], 20, config=plain, listening=False)
    assert ev.rel_err < -0.5, ev  # the test above would fail
    root = POMCP(T.Tiger(horizon), replace(plain, seed=3), T.particles(0.5))
    _, info = root.plan()
    assert info.visit_counts[T.LISTEN] < 10  # starved, though it is the only good action


# --- the opt-in settings ---------------------------------------------------------------

def walk(node: HistoryNode) -> Iterator[HistoryNode]:
    yield node
    for anode in (node.actions or {}).values():
        for child in anode.children.values():
            yield from walk(child)


def test_bellman_values_satisfy_the_tree_recursion() -> None:
    planner = POMCP(T.Tiger(4), T.solving_config(4, 3000), T.particles(0.5))
    _, info = planner.plan()
    checked = 0
    for node in walk(planner.root):
        assert isinstance(node, StatsHistoryNode)
        tried = [a for a in (node.actions or {}).values() if a.n]
        for anode in tried:
            assert isinstance(anode, StatsActionNode)
            below = sum(c.n * c.v for c in anode.children.values())  # type: ignore[attr-defined]
            assert anode.value == pytest.approx(anode.reward + T.GAMMA * below / anode.n,
                                                abs=1e-9)
            checked += 1
        if tried:
            assert node.v == max(a.value for a in tried)
    assert checked > 200  # nearly every history of four steps
    assert planner.root.actions is not None
    assert info.action_values == {a: n.value for a, n in planner.root.actions.items()}


def test_range_scaled_exploration_uses_the_spread_of_returns() -> None:
    # one step from b = 0.5: the returns are -1 (listen), -100 and +10 (a door)
    planner = POMCP(T.Tiger(1), T.solving_config(1, 500), T.particles(0.5))
    _, info = planner.plan()
    assert info.extra["root_exploration"] == 1.0 * 110
    assert info.action_values[T.LISTEN] == -1.0
    assert info.visit_counts[T.LISTEN] > info.visit_counts[T.OPEN_LEFT]
    # Below 1 the constant can starve: here both doors paid -100 twice, the spread seen
    # stayed 99, and a bonus of 0.5 * 99 * sqrt(ln 500 / 2) = 87 never lifted them again.
    timid = POMCP(T.Tiger(1), replace(T.solving_config(1, 500), exploration=0.5),
                  T.particles(0.5))
    _, info = timid.plan()
    assert info.extra["root_exploration"] == 0.5 * 99
    assert info.visit_counts == {T.LISTEN: 495, T.OPEN_LEFT: 2, T.OPEN_RIGHT: 2}


def test_default_settings_keep_the_plain_nodes() -> None:
    planner = POMCP(T.Tiger(3), tiger_config(3, 200), T.particles(0.5))
    _, info = planner.plan()
    assert type(planner.root) is HistoryNode and "root_exploration" not in info.extra
    assert planner.root.actions is not None
    assert all(type(a) is ActionNode for a in planner.root.actions.values())
