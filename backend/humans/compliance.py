"""Compliance draws: a Beta distribution over the probability of following the robot.

The paper's static populations draw each turn's compliance probability from Beta(a, b); a fixed
float is allowed too, which makes tests and ablations exact.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass


@dataclass(frozen=True)
class BetaSpec:
    """Beta(a, b) with a, b > 0 (counts of compliant and non-compliant pseudo-observations)."""

    a: float
    b: float

    def __post_init__(self) -> None:
        for label, value in (("a", self.a), ("b", self.b)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"beta parameter {label} must be a finite number > 0, "
                                 f"got {value!r}")

    @property
    def mean(self) -> float:
        return self.a / (self.a + self.b)

    def sample(self, rng: random.Random) -> float:
        return rng.betavariate(self.a, self.b)

    def __str__(self) -> str:
        return f"beta({self.a:g},{self.b:g})"


Compliance = BetaSpec | float
"""A per-turn compliance draw: a Beta distribution or a fixed probability."""


def check_unit(label: str, value: float) -> float:
    """Return ``value`` as a float if it is a probability, else raise a ValueError naming it."""
    number = float(value)
    if not (math.isfinite(number) and 0.0 <= number <= 1.0):
        raise ValueError(f"{label} must be in [0, 1], got {value!r}")
    return number


def check_compliance(value: Compliance) -> Compliance:
    if isinstance(value, BetaSpec):
        return value
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"compliance must be a BetaSpec or a probability, got {value!r}")
    return check_unit("compliance", value)


def draw(value: Compliance, rng: random.Random) -> float:
    """One turn's compliance probability (a fixed float consumes no randomness)."""
    return value.sample(rng) if isinstance(value, BetaSpec) else value


def describe_compliance(value: Compliance) -> dict[str, object]:
    if isinstance(value, BetaSpec):
        return {"beta": [value.a, value.b], "mean": value.mean}
    return {"fixed": value, "mean": value}


def clip_unit(value: float) -> float:
    return min(1.0, max(0.0, value))
