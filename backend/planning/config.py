"""The search settings of ``backend.planning.pomcp`` (frozen, validated on construction).

Errors: PlanningError for an invalid configuration (and, raised by the planner, for planning
from an empty belief).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal


class PlanningError(Exception):
    """Invalid planner configuration or an impossible planning request."""


ExplorationScale = Literal["fixed", "range"]
Backup = Literal["mean", "bellman"]
Final = Literal["value", "visits"]


@dataclass(frozen=True)
class PlannerConfig:
    """Frozen search settings. ``epsilon`` cuts the search where ``gamma**depth < epsilon``;
    ``max_depth`` overrides that cut (required when gamma is 1)."""

    n_sims: int = 100
    max_time_s: float | None = None
    gamma: float = 0.99
    epsilon: float = 0.99**30
    exploration: float = 20.0  # c in UCB1: V + c * sqrt(ln N(h) / N(ha))
    # "range": c above is multiplied by (max - min) of the returns seen through the node
    exploration_scale: ExplorationScale = "fixed"
    # "bellman": Q(ha) = mean reward + gamma * sum_o N(hao) V(hao) / N(ha), V(h) = max_a Q(ha)
    backup: Backup = "mean"
    seed: int = 0
    max_depth: int | None = None
    max_node_particles: int = 1000  # particles kept per history node
    min_particles: int = 20  # below this after update(), the belief is reinvigorated
    reinvigoration_tries: int = 2000
    root_min_visits: int = 0  # every root action is tried this often before UCB takes over
    # the model's preferred actions start with this many pretend visits at preferred_value
    # (None: the expanded node's leaf estimate); 0: no prior
    preferred_visits: int = 0
    preferred_value: float | None = None
    final: Final = "value"  # the answer: the best valued root action, or the most visited

    def __post_init__(self) -> None:
        if self.n_sims < 1 and self.max_time_s is None:
            raise PlanningError("n_sims must be at least 1 (or give max_time_s)")
        if self.max_time_s is not None and not (math.isfinite(self.max_time_s)
                                                and self.max_time_s > 0):
            raise PlanningError("max_time_s must be a positive, finite number of seconds")
        if not 0 < self.gamma <= 1:
            raise PlanningError("gamma must be in (0, 1]")
        if self.max_depth is None and (self.gamma == 1 or not 0 < self.epsilon < 1):
            raise PlanningError("with gamma = 1 or epsilon outside (0, 1) give max_depth")
        if self.max_depth is not None and self.max_depth < 1:
            raise PlanningError("max_depth must be at least 1")
        if not self.exploration >= 0:  # also refuses NaN
            raise PlanningError("exploration must not be negative")
        for name, allowed in (("exploration_scale", ("fixed", "range")),
                              ("backup", ("mean", "bellman")), ("final", ("value", "visits"))):
            if getattr(self, name) not in allowed:
                raise PlanningError(f"{name} must be '{allowed[0]}' or '{allowed[1]}', "
                                    f"not {getattr(self, name)!r}")
        if self.max_node_particles < 1 or self.min_particles < 0:
            raise PlanningError("particle limits must be positive")
        if self.reinvigoration_tries < 0 or self.root_min_visits < 0:
            raise PlanningError("reinvigoration_tries and root_min_visits must not be negative")
        if self.preferred_visits < 0:
            raise PlanningError("preferred_visits must not be negative")
        if self.preferred_value is not None and not math.isfinite(self.preferred_value):
            raise PlanningError("preferred_value must be a finite number (or None)")

    @property
    def depth_limit(self) -> int:
        """The deepest depth simulated: the largest d with gamma**d >= epsilon."""
        if self.max_depth is not None:
            return self.max_depth
        return math.floor(math.log(self.epsilon) / math.log(self.gamma) + 1e-9)
