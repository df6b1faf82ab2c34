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

import random
from functools import cache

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


def q_values(b: float, steps_left: int, accuracy: float = ACCURACY) -> dict[int, float]:
    """Exact Q(b, a) with ``steps_left`` actions to go (undiscounted)."""
    if steps_left < 1:
        raise ValueError("q_values needs at least one step left")
    rest = steps_left - 1
    p_left = hear_left_probability(b, accuracy)
    listen = (LISTEN_REWARD
              + p_left * exact_value(posterior(b, True, accuracy), rest, accuracy)
              + (1 - p_left) * exact_value(posterior(b, False, accuracy), rest, accuracy))
    after_open = exact_value(0.5, rest, accuracy)  # the tiger is re-placed uniformly
    return {
        LISTEN: listen,
        OPEN_LEFT: open_reward(b, OPEN_LEFT) + after_open,
        OPEN_RIGHT: open_reward(b, OPEN_RIGHT) + after_open,
    }


def exact_value(b: float, steps_left: int, accuracy: float = ACCURACY) -> float:
    """The optimal expected (undiscounted) return with ``steps_left`` actions to go."""
    return _value(round(b, 12), steps_left, accuracy)


@cache
def _value(b: float, steps_left: int, accuracy: float) -> float:
    if steps_left <= 0:
        return 0.0
    return max(q_values(b, steps_left, accuracy).values())


def optimal_action(b: float, steps_left: int, accuracy: float = ACCURACY) -> int:
    q = q_values(b, steps_left, accuracy)
    return max(q, key=lambda a: q[a])
