"""The generative-model protocol the planner searches over (as in pomdp_py / POMDPs.jl).

A model never mutates a state: ``step`` returns a new one. Observations must be hashable; they
key the history tree. A model may offer its own ``rollout`` (a fast, domain-specific default
policy); otherwise the planner rolls out uniformly random actions through ``step``.
"""

from __future__ import annotations

import random
from collections.abc import Hashable, Sequence
from typing import Protocol, TypeVar, runtime_checkable

S = TypeVar("S")
A = TypeVar("A", bound=Hashable)
Obs = TypeVar("Obs", bound=Hashable, covariant=True)
S_contra = TypeVar("S_contra", contravariant=True)


@runtime_checkable
class GenerativeModel(Protocol[S, A, Obs]):
    def actions(self, state: S) -> Sequence[A]:
        """Legal actions in ``state`` (never empty for a non-terminal state)."""
        ...

    def step(self, state: S, action: A, rng: random.Random) -> tuple[S, Obs, float, bool]:
        """Sample (next_state, observation, reward, terminal)."""
        ...


@runtime_checkable
class RolloutModel(Protocol[S_contra]):
    def rollout(self, state: S_contra, rng: random.Random, depth: int, max_depth: int,
                gamma: float) -> float:
        """Discounted return of a default policy from ``state`` at ``depth`` until a terminal
        state or ``max_depth``."""
        ...
