"""POMCP on the Tiger POMDP against exact finite-horizon value iteration (see tiger.py)."""

from __future__ import annotations

import math
import random
import statistics

import pytest

from backend.planning.pomcp import POMCP, PlannerConfig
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
