"""The classic Tiger POMDP (Kaelbling, Littman & Cassandra 1998) as a generative model for the
generic planner, with an exact finite-horizon belief-space value iteration to check it against.

A tiger is behind the left or the right door. Listening costs 1 and hears the tiger's side
correctly with probability ``accuracy`` (0.85); opening the tiger's door costs 100, the other
door pays 10, and after any opening the tiger is re-placed uniformly at random (the observation
is then an uninformative ``RESET``). A state is ``(tiger_side, t)``; the episode is terminal
once ``t`` reaches the horizon ``H``.

Beliefs are written ``b = P(tiger is left)``. This is a test helper, not a test module.
"""

from __future__ import annotations

import math
import random
import statistics
from dataclasses import dataclass
from functools import cache
from typing import Protocol

from backend.planning.pomcp import POMCP, PlannerConfig

LEFT, RIGHT = 0, 1
LISTEN, OPEN_LEFT, OPEN_RIGHT = 0, 1, 2
ACTIONS = (LISTEN, OPEN_LEFT, OPEN_RIGHT)
HEAR_LEFT, HEAR_RIGHT, RESET = "hear-left", "hear-right", "reset"

LISTEN_REWARD = -1.0
TIGER_REWARD = -100.0
TREASURE_REWARD = 10.0
ACCURACY = 0.85

TigerState = tuple[int, int]


class Tiger:
    """The Tiger POMDP with horizon ``horizon`` (number of actions in an episode)."""

    def __init__(self, horizon: int, accuracy: float = ACCURACY) -> None:
        if horizon < 1:
            raise ValueError("horizon must be at least 1")
        self.horizon = horizon
        self.accuracy = accuracy

    def actions(self, state: TigerState) -> tuple[int, ...]:
        return ACTIONS

    def step(self, state: TigerState, action: int,
             rng: random.Random) -> tuple[TigerState, str, float, bool]:
        side, t = state
        t1 = t + 1
        terminal = t1 >= self.horizon
        if action == LISTEN:
            correct = rng.random() < self.accuracy
            heard = side if correct else 1 - side
            obs = HEAR_LEFT if heard == LEFT else HEAR_RIGHT
            return (side, t1), obs, LISTEN_REWARD, terminal
        if action not in (OPEN_LEFT, OPEN_RIGHT):
            raise ValueError(f"unknown Tiger action {action!r}")
        opened = LEFT if action == OPEN_LEFT else RIGHT
        reward = TIGER_REWARD if opened == side else TREASURE_REWARD
        new_side = LEFT if rng.random() < 0.5 else RIGHT
        return (new_side, t1), RESET, reward, terminal


class ListeningTiger(Tiger):
    """Tiger whose rollouts listen to the end: a default policy that never opens a door, as
    a domain's "safe" action (the planner's RolloutModel hook). Uniformly random rollouts
    open a door two steps in three, -14.2 a step on average, far below any sensible policy."""

    def rollout(self, state: TigerState, rng: random.Random, depth: int, max_depth: int,
                gamma: float) -> float:
        steps = min(self.horizon - state[1], max_depth - depth + 1)
        return -float(steps) if gamma == 1 else -(1 - gamma**steps) / (1 - gamma)


def initial_state(rng: random.Random) -> TigerState:
    return (LEFT if rng.random() < 0.5 else RIGHT, 0)


def particles(p_left: float, n: int = 1000, t: int = 0) -> list[TigerState]:
    """An unweighted belief with ``round(p_left * n)`` tiger-left particles."""
    n_left = round(p_left * n)
    return [(LEFT, t)] * n_left + [(RIGHT, t)] * (n - n_left)


# --- exact belief-space value iteration --------------------------------------------------

def hear_left_probability(b: float, accuracy: float = ACCURACY) -> float:
    return accuracy * b + (1 - accuracy) * (1 - b)


def posterior(b: float, heard_left: bool, accuracy: float = ACCURACY) -> float:
    """P(tiger left | b, one listen result)."""
    if heard_left:
        return accuracy * b / hear_left_probability(b, accuracy)
    return (1 - accuracy) * b / (1 - hear_left_probability(b, accuracy))


def open_reward(b: float, action: int) -> float:
    """Expected immediate reward of opening a door at belief ``b``."""
    p_tiger = b if action == OPEN_LEFT else 1 - b
    return p_tiger * TIGER_REWARD + (1 - p_tiger) * TREASURE_REWARD


def q_values(b: float, steps_left: int, accuracy: float = ACCURACY,
             gamma: float = 1.0) -> dict[int, float]:
    """Exact Q(b, a) with ``steps_left`` actions to go, later rewards discounted by ``gamma``
    per step (1: undiscounted)."""
    if steps_left < 1:
        raise ValueError("q_values needs at least one step left")
    rest = steps_left - 1
    p_left = hear_left_probability(b, accuracy)
    listen = (LISTEN_REWARD
              + gamma * p_left * exact_value(posterior(b, True, accuracy), rest, accuracy, gamma)
              + gamma * (1 - p_left)
              * exact_value(posterior(b, False, accuracy), rest, accuracy, gamma))
    after_open = gamma * exact_value(0.5, rest, accuracy, gamma)  # the tiger is re-placed
    return {
        LISTEN: listen,
        OPEN_LEFT: open_reward(b, OPEN_LEFT) + after_open,
        OPEN_RIGHT: open_reward(b, OPEN_RIGHT) + after_open,
    }


def exact_value(b: float, steps_left: int, accuracy: float = ACCURACY,
                gamma: float = 1.0) -> float:
    """The optimal expected return (discounted by ``gamma``) with ``steps_left`` actions to go."""
    return _value(round(b, 12), steps_left, accuracy, gamma)


@cache
def _value(b: float, steps_left: int, accuracy: float, gamma: float) -> float:
    if steps_left <= 0:
        return 0.0
    return max(q_values(b, steps_left, accuracy, gamma).values())


def optimal_action(b: float, steps_left: int, accuracy: float = ACCURACY,
                   gamma: float = 1.0) -> int:
    q = q_values(b, steps_left, accuracy, gamma)
    return max(q, key=lambda a: q[a])


# --- judging a policy by its exact expected return ---------------------------------------

@dataclass(frozen=True)
class Episode:
    """One episode of a policy in a true Tiger.

    ``raw`` is the discounted return actually received. ``estimate`` is the same policy's
    expected return written by the performance-difference identity for finite horizons,

        E[raw] = V*_H(b_0) - E[ sum_t gamma^t (V*_{H-t}(b_t) - Q*_{H-t}(b_t, a_t)) ],

    with b_t the exact belief after the episode's first t steps and a_t the policy's choice.
    Each term is exact value iteration, so ``estimate`` is unbiased for E[raw] yet varies only
    through the policy's choices (an always-optimal policy scores V*_H(b_0) every episode);
    ``raw - estimate`` sums martingale differences with mean zero, and ``variance`` adds up
    their exact conditional variances: its mean over episodes is Var(raw - estimate), even
    when a rare -100 happened to be missing from the episodes played.
    """

    raw: float
    estimate: float
    variance: float
    agreed: int  # decisions matching the exact optimal action
    decisions: int


class Agent(Protocol):
    def act(self) -> int: ...
    def observe(self, action: int, observation: str) -> None: ...


def step_variance(b: float, action: int, steps_left: int, gamma: float) -> float:
    """Var(reward + gamma * V*_{steps_left - 1}(next belief) | belief b, action)."""
    if action == LISTEN:
        p = hear_left_probability(b)
        rest = steps_left - 1
        spread = gamma * (exact_value(posterior(b, True), rest, gamma=gamma)
                          - exact_value(posterior(b, False), rest, gamma=gamma))
        return p * (1 - p) * spread**2
    p_tiger = b if action == OPEN_LEFT else 1 - b  # either way the belief resets to 0.5
    return p_tiger * (1 - p_tiger) * (TREASURE_REWARD - TIGER_REWARD) ** 2


def play(agent: Agent, horizon: int, gamma: float, env: random.Random) -> Episode:
    """Play one episode from a uniform belief; ``env`` is the world's randomness."""
    model = Tiger(horizon)
    state = initial_state(env)
    belief = 0.5
    raw = regret = variance = 0.0
    discount = 1.0
    agreed = decisions = 0
    for t in range(horizon):
        action = agent.act()
        q = q_values(belief, horizon - t, gamma=gamma)
        best = max(q.values())
        regret += discount * (best - q[action])
        variance += discount**2 * step_variance(belief, action, horizon - t, gamma)
        decisions += 1
        agreed += best - q[action] <= 1e-9  # a tie (two doors at b = 0.5) agrees
        state, obs, reward, terminal = model.step(state, action, env)
        raw += discount * reward
        discount *= gamma
        belief = 0.5 if obs == RESET else posterior(belief, obs == HEAR_LEFT)
        if terminal:
            break
        agent.observe(action, obs)
    return Episode(raw, exact_value(0.5, horizon, gamma=gamma) - regret, variance, agreed,
                   decisions)


class PlannerAgent:
    """POMCP acting online: plan, act, move the tree to the real observation."""

    def __init__(self, model: Tiger, config: PlannerConfig, rng: random.Random) -> None:
        self.planner = POMCP(model, config, particles(0.5))
        self.rng = rng

    def act(self) -> int:
        return self.planner.plan(self.rng)[0]

    def observe(self, action: int, observation: str) -> None:
        self.planner.update(action, observation, self.rng)
        assert not self.planner.last_update_deprived


# --- the discounted benchmark shared by test_tiger.py and bench/tiger.py ------------------

GAMMA = 0.95
# simulations per decision (the budgets at horizons 5 and 10), tree reuse between
# decisions, ListeningTiger's rollouts: the test's and the benchmark's settings
BUDGETS = {3: 600, 5: 2000, 10: 5000}


def solving_config(horizon: int, n_sims: int, seed: int = 0) -> PlannerConfig:
    """The planner's opt-in settings against starvation: UCB's constant measured in units of
    the returns' spread at each node (1: Silver & Veness' c = R_hi - R_lo), Bellman backups."""
    return PlannerConfig(n_sims=n_sims, gamma=GAMMA, max_depth=horizon, exploration=1.0,
                         exploration_scale="range", backup="bellman", seed=seed)


@dataclass(frozen=True)
class Evaluation:
    """The planner's expected discounted return from a uniform belief, over ``episodes``.

    ``mean_return`` is the mean of ``Episode.estimate`` (unbiased; it varies only with the
    planner's choices) and ``stderr`` its sample standard error; ``raw_minus`` is the mean of
    ``raw - estimate`` (zero in expectation) with its standard error ``raw_minus_se`` from
    the exact conditional variances (``Episode.variance``).
    """

    horizon: int
    n_sims: int
    episodes: int
    exact: float
    mean_return: float
    stderr: float
    raw_minus: float
    raw_minus_se: float
    agreement: float  # share of decisions matching the exact optimal action

    @property
    def rel_err(self) -> float:
        return (self.mean_return - self.exact) / abs(self.exact)


def evaluate(horizon: int, n_sims: int, episodes: int, first: int = 0,
             config: PlannerConfig | None = None, listening: bool = True) -> Evaluation:
    """Play episodes ``first .. first + episodes - 1`` online (planner and world seeded
    apart) with ``config`` (default: ``solving_config`` with ``n_sims``) and ListeningTiger's
    rollouts, or uniformly random ones if not ``listening``."""
    cfg = config if config is not None else solving_config(horizon, n_sims)
    results = []
    for ep in range(first, first + episodes):
        model = ListeningTiger(horizon) if listening else Tiger(horizon)
        agent = PlannerAgent(model, cfg, random.Random(ep))
        results.append(play(agent, horizon, GAMMA, random.Random(1_000_000 + ep)))
    estimates = [r.estimate for r in results]
    return Evaluation(
        horizon, cfg.n_sims, episodes, exact_value(0.5, horizon, gamma=GAMMA),
        statistics.fmean(estimates), statistics.stdev(estimates) / math.sqrt(episodes),
        statistics.fmean(r.raw - r.estimate for r in results),
        math.sqrt(statistics.fmean(r.variance for r in results) / episodes),
        sum(r.agreed for r in results) / sum(r.decisions for r in results))
