"""Dynamic users (paper, "Simulated Human Experiments"): compliance that follows the interaction.

Expertise stays fixed; the compliance Beta(a, b) counts move with what the human observes at the
start of each ``act`` call about the turn just played. Moving "towards compliance" by k adds
``k * step`` to a and removes it from b, each count then clamped to [min_count, max_count] (the
original moved counts by 5 within [10, 90], so a + b stays near 100 for the paper's priors).
"""

from __future__ import annotations

import math
import random
from dataclasses import asdict, dataclass

from backend.domain.actions import HumanAction, InterventionKind
from backend.domain.grid import GridMap
from backend.domain.views import HumanView
from backend.humans.behaviour import ResponsiveHuman
from backend.humans.compliance import BetaSpec, check_unit, clip_unit
from backend.humans.planner import DEFAULT_RANDOM_MOVES
from backend.humans.static import check_bonus


@dataclass(frozen=True)
class DynamicRules:
    """How much (in units of ``step`` counts) each observation moves compliance.

    Positive gains move towards compliance, positive penalties away; a negative value reverses a
    rule (e.g. a user who likes being taken over). A "success" is a turn that moved the team
    without a fall because the robot took control or because the human had complied with the
    robot's previous intervention. ``random_reset_prob`` is the original's chance that a turn's
    p is drawn from U(0, 1) instead of the counts (0.4 there; 0 by default here).
    """

    take_control_penalty: float = 0.0
    explanation_gain: float = 0.0
    success_gain: float = 0.0
    fall_penalty: float = 0.0
    step: float = 5.0
    min_count: float = 10.0
    max_count: float = 90.0
    random_reset_prob: float = 0.0
    name: str = "custom"

    def __post_init__(self) -> None:
        for label in ("take_control_penalty", "explanation_gain", "success_gain",
                      "fall_penalty"):
            if not math.isfinite(getattr(self, label)):
                raise ValueError(f"{label} must be a finite number")
        if not (math.isfinite(self.step) and self.step > 0):
            raise ValueError(f"step must be > 0, got {self.step!r}")
        if not (0 < self.min_count <= self.max_count < math.inf):
            raise ValueError("counts need 0 < min_count <= max_count, got "
                             f"[{self.min_count!r}, {self.max_count!r}]")
        check_unit("random_reset_prob", self.random_reset_prob)

    # --- the paper's Dynamic Users -----------------------------------------------------
    @classmethod
    def dislikes_take_control(cls) -> DynamicRules:
        """Compliance drops by one step after every take-control."""
        return cls(take_control_penalty=1.0, name="dislikes_take_control")

    @classmethod
    def likes_explanations(cls) -> DynamicRules:
        """Compliance rises by one step after every explained intervention."""
        return cls(explanation_gain=1.0, name="likes_explanations")

    @classmethod
    def outcome_driven(cls) -> DynamicRules:
        """Compliance rises gradually with success (a fifth of a step) and drops a full step
        after a fall: the paper's "increase gradually ... reduce after failing"."""
        return cls(success_gain=0.2, fall_penalty=1.0, name="outcome_driven")

    @classmethod
    def preset(cls, name: str) -> DynamicRules:
        """A preset by name; short aliases are accepted (``take_control``, ``explanations``,
        ``outcome``)."""
        factory = _PRESETS.get(name.strip().lower())
        if factory is None:
            known = ", ".join(sorted(_PRESETS))
            raise ValueError(f"unknown dynamic rule {name!r}; known rules: {known}")
        return factory()


_PRESETS = {
    "dislikes_take_control": DynamicRules.dislikes_take_control,
    "take_control": DynamicRules.dislikes_take_control,
    "likes_explanations": DynamicRules.likes_explanations,
    "explanations": DynamicRules.likes_explanations,
    "outcome_driven": DynamicRules.outcome_driven,
    "outcome": DynamicRules.outcome_driven,
}


class DynamicHuman(ResponsiveHuman):
    """A user with fixed expertise ``psi`` whose compliance counts start at ``initial`` and
    move according to ``rules``. ``explanation_bonus`` is added to each explained turn's draw
    (0.2 for dynamic users in the original implementation, 0.1 for static ones);
    ``oracle_map`` and ``random_moves`` are as for ``StaticHuman``.

    Deterministic given the rng: the count updates draw no randomness, and every ``act`` call
    counts as one observation of the turn described by its view, so call it once per turn.
    """

    def __init__(
        self,
        psi: float,
        initial: BetaSpec,
        rules: DynamicRules,
        *,
        explanation_bonus: float = 0.2,
        detect_share: float = 0.5,
        spontaneous_detect: float = 0.0,
        oracle_map: GridMap | None = None,
        random_moves: str = DEFAULT_RANDOM_MOVES,
    ) -> None:
        super().__init__(psi, detect_share=detect_share, spontaneous_detect=spontaneous_detect,
                         oracle_map=oracle_map, random_moves=random_moves)
        if not isinstance(initial, BetaSpec):
            raise ValueError(f"initial must be a BetaSpec, got {initial!r}")
        self.initial = initial
        self.rules = rules
        self.explanation_bonus = check_bonus(explanation_bonus)
        self.reset()

    @property
    def counts(self) -> BetaSpec:
        return BetaSpec(self._a, self._b)

    @property
    def compliance_mean(self) -> float:
        return self._a / (self._a + self._b)

    def reset(self) -> None:
        self._a = float(self.initial.a)
        self._b = float(self.initial.b)
        self._complied_with: HumanAction | None = None

    def describe(self) -> dict[str, object]:
        return {
            "model": "dynamic",
            **super().describe(),
            "initial": {"beta": [self.initial.a, self.initial.b], "mean": self.initial.mean},
            "rules": asdict(self.rules),
            "explanation_bonus": self.explanation_bonus,
            "counts": [self._a, self._b],
        }

    def __repr__(self) -> str:
        return (f"DynamicHuman(psi={self.psi:g}, initial={self.initial}, "
                f"rules={self.rules.name}, counts=({self._a:g},{self._b:g}))")

    # --- hooks -------------------------------------------------------------------------
    def _compliance(self, view: HumanView, rng: random.Random) -> float:
        reset = self.rules.random_reset_prob
        if reset > 0.0 and rng.random() < reset:
            p = rng.random()
        else:
            p = rng.betavariate(self._a, self._b)
        if view.last_robot.explains:
            p += self.explanation_bonus
        return clip_unit(p)

    def _observe(self, view: HumanView) -> None:
        if view.last_human is None:  # first turn of a round: nothing happened yet
            self._complied_with = None
            return
        rules, robot = self.rules, view.last_robot
        took_control = robot.kind is InterventionKind.TAKE_CONTROL
        if took_control:
            self._shift(-rules.take_control_penalty)
        if robot.explains:
            self._shift(rules.explanation_gain)
        moved = not view.last_human.is_detect and robot.kind is not InterventionKind.INTERRUPT
        if view.last_fell:
            self._shift(-rules.fall_penalty)
        elif moved and (took_control or view.last_human == self._complied_with):
            self._shift(rules.success_gain)

    def _chose(self, view: HumanView, action: HumanAction, complied: bool) -> None:
        self._complied_with = action if complied else None

    def _shift(self, k: float) -> None:
        if k == 0.0:
            return
        delta = k * self.rules.step
        lo, hi = self.rules.min_count, self.rules.max_count
        self._a = min(hi, max(lo, self._a + delta))
        self._b = min(hi, max(lo, self._b - delta))
