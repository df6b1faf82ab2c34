"""The robot's belief about how compliant the human is: particles of Beta/Dirichlet counts.

There is one count vector per intervention type (interrupt, take-control, each with or without
explanation). With two categories a vector is Beta(complied, not complied); with three it is a
Dirichlet over (complied, opposed, detected). Particles are immutable tuples, so nothing a
simulation does can change the root belief.

The real update after an observed response is exact Bayesian filtering of a mixture of
conjugate priors: resample particles in proportion to the predictive probability each gave the
response, then add one count to that category in every particle. When all particles agree (the
paper's Beta(1,1) start) this is just the conjugate update: counts = prior + observed.
"""

from __future__ import annotations

import random
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

from backend.domain.actions import HumanResponse, RobotAction

N_TYPES = 4  # RobotAction 1..4


def intervention_type(action: int) -> int:
    """Index of an intervening RobotAction's count vector (0..3)."""
    if not 1 <= action <= N_TYPES:
        raise ValueError(f"{action!r} is not an intervention")
    return action - 1


def response_category(response: HumanResponse, categories: int) -> int:
    if response is HumanResponse.COMPLIED:
        return 0
    if response is HumanResponse.NO_INTERVENTION:
        raise ValueError("a response to no intervention carries no compliance evidence")
    if categories == 2 or response is HumanResponse.OPPOSED:
        return 1
    return 2


@dataclass(frozen=True)
class ComplianceBelief:
    particles: tuple[tuple[int, ...], ...]
    categories: int = 2

    @classmethod
    def uniform(cls, n_particles: int = 1000, *, categories: int = 2,
                prior: Sequence[int] | None = None) -> ComplianceBelief:
        """All particles at the same prior (default all-ones: Beta(1,1) / Dirichlet(1,1,1)):
        ``categories`` counts for every intervention type, or ``categories`` counts per type
        (RobotAction 1..4 in order) for a user who answers each type differently."""
        if categories not in (2, 3):
            raise ValueError("categories must be 2 (Beta) or 3 (Dirichlet)")
        if n_particles < 1:
            raise ValueError("n_particles must be at least 1")
        one = tuple(prior) if prior is not None else (1,) * categories
        if len(one) not in (categories, categories * N_TYPES) or min(one) <= 0:
            raise ValueError(f"prior must be {categories} positive counts (or "
                             f"{categories * N_TYPES}: that many per intervention type)")
        counts = one * N_TYPES if len(one) == categories else one
        return cls(particles=(counts,) * n_particles, categories=categories)

    @classmethod
    def from_particles(cls, particles: Sequence[Sequence[int]], *,
                       categories: int = 2) -> ComplianceBelief:
        """A mixture prior, e.g. particles drawn from a hyper-prior over Beta parameters."""
        width = categories * N_TYPES
        rows = tuple(tuple(p) for p in particles)
        if not rows or any(len(p) != width or min(p) <= 0 for p in rows):
            raise ValueError(f"each particle needs {width} positive counts")
        return cls(particles=rows, categories=categories)

    def update(self, action: int, response: HumanResponse,
               rng: random.Random) -> ComplianceBelief:
        """Posterior after seeing ``response`` to the intervention ``action``."""
        k = self.categories
        base = intervention_type(action) * k
        cat = base + response_category(response, k)
        particles = self.particles
        if len(self.distinct) > 1:  # a real mixture: reweight by predictive probability
            weights = [p[cat] / sum(p[base:base + k]) for p in particles]
            particles = tuple(rng.choices(particles, weights=weights, k=len(particles)))
        updated = tuple((*p[:cat], p[cat] + 1, *p[cat + 1:]) for p in particles)
        return ComplianceBelief(particles=updated, categories=k)

    @cached_property
    def distinct(self) -> tuple[tuple[int, ...], ...]:
        """The different particles (one when all agree, as with the paper's uniform start)."""
        return tuple(dict.fromkeys(self.particles))

    def mean_compliance(self, action: int) -> float:
        k = self.categories
        base = intervention_type(action) * k
        if len(self.distinct) == 1:
            only = self.distinct[0]
            return only[base] / sum(only[base:base + k])
        total = 0.0
        for p in self.particles:
            total += p[base] / sum(p[base:base + k])
        return total / len(self.particles)

    def summary(self) -> dict[str, object]:
        """Mean compliance per intervention type and the first particle's counts (all
        particles share them unless the prior was a mixture)."""
        names = [RobotAction(t + 1).name.lower() for t in range(N_TYPES)]
        return {
            "mean_compliance": {n: round(self.mean_compliance(t + 1), 4)
                                for t, n in enumerate(names)},
            "counts": list(self.particles[0]),
            "n_particles": len(self.particles),
            "distinct_particles": len(self.distinct),
        }
