"""Static users (paper, "Simulated Human Experiments"): fixed expertise and compliance."""

from __future__ import annotations

import math
import random

from backend.domain.grid import GridMap
from backend.domain.views import HumanView
from backend.humans.behaviour import ResponsiveHuman
from backend.humans.compliance import (
    Compliance,
    check_compliance,
    clip_unit,
    describe_compliance,
    draw,
)
from backend.humans.planner import DEFAULT_RANDOM_MOVES


def check_bonus(value: float) -> float:
    number = float(value)
    if not (math.isfinite(number) and -1.0 <= number <= 1.0):
        raise ValueError(f"explanation_bonus must be in [-1, 1], got {value!r}")
    return number


class StaticHuman(ResponsiveHuman):
    """A user whose expertise ``psi`` and compliance distribution never change.

    Each turn after an intervention it draws p from ``compliance`` (a Beta or a fixed
    probability), adds ``explanation_bonus`` when the intervention came with an explanation,
    clips p to [0, 1] and responds as described in ``backend.humans.behaviour``.

    ``spontaneous_detect`` (default 0, the paper's model) is the chance that, on a free turn,
    the human senses the unknown cell it is about to enter instead of stepping on it.
    ``oracle_map`` makes the greedy branch plan on the true map: the original implementation's
    behaviour, knowledge no real participant has; leave it None unless reproducing that code.
    ``random_moves`` (``"safe"``, the default, or ``"any"``) says whether the random moves of
    expertise < 1 avoid holes and believed-slippery cells (``backend.humans.planner``).
    """

    def __init__(
        self,
        psi: float,
        compliance: Compliance,
        *,
        explanation_bonus: float = 0.1,
        detect_share: float = 0.5,
        spontaneous_detect: float = 0.0,
        oracle_map: GridMap | None = None,
        random_moves: str = DEFAULT_RANDOM_MOVES,
    ) -> None:
        super().__init__(psi, detect_share=detect_share, spontaneous_detect=spontaneous_detect,
                         oracle_map=oracle_map, random_moves=random_moves)
        self.compliance = check_compliance(compliance)
        self.explanation_bonus = check_bonus(explanation_bonus)

    def _compliance(self, view: HumanView, rng: random.Random) -> float:
        p = draw(self.compliance, rng)
        if view.last_robot.explains:
            p += self.explanation_bonus
        return clip_unit(p)

    def describe(self) -> dict[str, object]:
        return {
            "model": "static",
            **super().describe(),
            "compliance": describe_compliance(self.compliance),
            "explanation_bonus": self.explanation_bonus,
        }

    def __repr__(self) -> str:
        return f"StaticHuman(psi={self.psi:g}, compliance={self.compliance})"
