"""The interface every robot policy implements, so the runner, server and bots use any of them.

A policy sees only a ``RobotView`` (its own knowledge, never the hidden map) and the random
generator it is given. Policies that learn during a round keep that state themselves and clear
it in ``reset()``, which the runner calls before every round. ``snapshot()`` returns that
state as plain JSON data and ``restore()`` takes it back, so a server can keep it in its
database between requests and any worker process can continue a round.
"""

from __future__ import annotations

import random
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

from backend.domain.actions import RobotAction
from backend.domain.views import RobotView


@dataclass(frozen=True)
class RobotDecision:
    """The robot's answer plus whatever it wants logged (planner statistics, belief summary)."""

    action: RobotAction
    info: Mapping[str, Any] = field(default_factory=dict)


@runtime_checkable
class RobotPolicy(Protocol):
    name: str

    def reset(self) -> None:
        """Forget everything learnt in the previous round."""

    def decide(self, view: RobotView, rng: random.Random) -> RobotDecision:
        """Answer the human's proposed action in ``view``."""
        ...

    def describe(self) -> dict[str, Any]:
        """Parameters to store with every round this policy plays."""
        ...

    def snapshot(self) -> dict[str, Any]:
        """What the policy has learnt so far in this round, as JSON-able data."""
        ...

    def restore(self, state: Mapping[str, Any]) -> None:
        """Continue from a ``snapshot()``; raises ValueError for data it cannot use."""


class NoAssistPolicy:
    """The baseline: the robot never intervenes."""

    name = "no_assist"

    def reset(self) -> None:
        return None

    def decide(self, view: RobotView, rng: random.Random) -> RobotDecision:
        return RobotDecision(RobotAction.NO_ASSIST)

    def describe(self) -> dict[str, Any]:
        return {"policy": self.name}

    def snapshot(self) -> dict[str, Any]:
        return {}

    def restore(self, state: Mapping[str, Any]) -> None:
        return None
