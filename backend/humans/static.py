"""Static users (paper, "Simulated Human Experiments"): fixed expertise and compliance.

A static user may also comply differently with each intervention kind (``by_kind``): for
example one who follows interruptions but undoes take-controls. ``TYPED_PRESETS`` names four
such users; ``StaticHuman.from_preset`` builds one.
"""

from __future__ import annotations

import math
import random
from collections.abc import Mapping

from backend.domain.actions import InterventionKind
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

KIND_NAMES: dict[InterventionKind, str] = {
    InterventionKind.INTERRUPT: "interrupt",
    InterventionKind.TAKE_CONTROL: "take_control",
}
"""The intervention kinds a compliance can be given for, with their spec and log names."""

TYPED_PRESETS: dict[str, tuple[float, float]] = {
    "follows_interrupts": (0.95, 0.05),
    "follows_take_control": (0.05, 0.95),
    "never": (0.0, 0.0),
    "always": (1.0, 1.0),
}
"""Named per-kind users: (compliance with interruptions, compliance with take-controls)."""

TYPED_DEFAULT_PSI = 0.7  # the paper's expertise, as for dynamic users
TYPED_DEFAULT_BONUS = 0.0  # so "never" and "always" hold exactly after explanations too


def check_bonus(value: float) -> float:
    number = float(value)
    if not (math.isfinite(number) and -1.0 <= number <= 1.0):
        raise ValueError(f"explanation_bonus must be in [-1, 1], got {value!r}")
    return number


def check_by_kind(
    by_kind: Mapping[InterventionKind, Compliance] | None,
) -> dict[InterventionKind, Compliance]:
    """A validated copy of a per-kind compliance mapping (keys: INTERRUPT, TAKE_CONTROL)."""
    if by_kind is None:
        return {}
    checked: dict[InterventionKind, Compliance] = {}
    for kind, value in by_kind.items():
        if kind not in KIND_NAMES:
            raise ValueError("by_kind keys must be InterventionKind.INTERRUPT or "
                             f"InterventionKind.TAKE_CONTROL, got {kind!r}")
        checked[InterventionKind(kind)] = check_compliance(value)
    return checked


def typed_preset(name: str) -> dict[InterventionKind, Compliance]:
    """A preset of ``TYPED_PRESETS`` as a ``by_kind`` mapping; ValueError for unknown names."""
    values = TYPED_PRESETS.get(name.strip().lower())
    if values is None:
        known = ", ".join(sorted(TYPED_PRESETS))
        raise ValueError(f"unknown typed preset {name!r}; known: {known}")
    interrupt, take_control = values
    return {InterventionKind.INTERRUPT: interrupt, InterventionKind.TAKE_CONTROL: take_control}


class StaticHuman(ResponsiveHuman):
    """A user whose expertise ``psi`` and compliance distribution never change.

    Each turn after an intervention it draws p from ``compliance`` (a Beta or a fixed
    probability), adds ``explanation_bonus`` when the intervention came with an explanation,
    clips p to [0, 1] and responds as described in ``backend.humans.behaviour``.

    ``by_kind`` (optional) maps ``InterventionKind.INTERRUPT`` and/or ``TAKE_CONTROL`` to a
    compliance that replaces ``compliance`` after that kind of intervention; ``compliance`` may
    be None when both kinds are given. Without ``by_kind`` the draws are exactly those of a
    plain static user (a fixed probability consumes no randomness, a Beta one draw).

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
        compliance: Compliance | None,
        *,
        explanation_bonus: float = 0.1,
        detect_share: float = 0.5,
        spontaneous_detect: float = 0.0,
        oracle_map: GridMap | None = None,
        random_moves: str = DEFAULT_RANDOM_MOVES,
        by_kind: Mapping[InterventionKind, Compliance] | None = None,
    ) -> None:
        super().__init__(psi, detect_share=detect_share, spontaneous_detect=spontaneous_detect,
                         oracle_map=oracle_map, random_moves=random_moves)
        self.by_kind = check_by_kind(by_kind)
        if compliance is None and len(self.by_kind) < len(KIND_NAMES):
            raise ValueError("compliance may be None only when by_kind gives both "
                             "interrupt and take_control")
        self.compliance = None if compliance is None else check_compliance(compliance)
        self.explanation_bonus = check_bonus(explanation_bonus)

    @classmethod
    def from_preset(
        cls,
        name: str,
        psi: float = TYPED_DEFAULT_PSI,
        *,
        explanation_bonus: float = TYPED_DEFAULT_BONUS,
        detect_share: float = 0.5,
        spontaneous_detect: float = 0.0,
        oracle_map: GridMap | None = None,
        random_moves: str = DEFAULT_RANDOM_MOVES,
    ) -> StaticHuman:
        """A per-kind user from ``TYPED_PRESETS``. The bonus is 0 unless given, so ``never``
        and ``always`` comply with probability exactly 0 and 1 after explanations too."""
        return cls(psi, None, explanation_bonus=explanation_bonus, by_kind=typed_preset(name),
                   detect_share=detect_share, spontaneous_detect=spontaneous_detect,
                   oracle_map=oracle_map, random_moves=random_moves)

    def compliance_for(self, kind: InterventionKind) -> Compliance:
        """The compliance drawn after an intervention of ``kind``."""
        spec = self.by_kind.get(kind, self.compliance)
        if spec is None:
            raise ValueError(f"no compliance for {kind!r}")
        return spec

    def _compliance(self, view: HumanView, rng: random.Random) -> float:
        # one draw from the kind's compliance (the only one without by_kind): the same stream
        p = draw(self.compliance_for(view.last_robot.kind), rng)
        if view.last_robot.explains:
            p += self.explanation_bonus
        return clip_unit(p)

    def describe(self) -> dict[str, object]:
        info: dict[str, object] = {
            "model": "static",
            **super().describe(),
            "compliance": (describe_compliance(self.compliance)
                           if self.compliance is not None else None),
            "explanation_bonus": self.explanation_bonus,
        }
        if self.by_kind:
            info["compliance_by_kind"] = {
                name: describe_compliance(self.compliance_for(kind))
                for kind, name in KIND_NAMES.items()}
        return info

    def __repr__(self) -> str:
        if not self.by_kind:
            return f"StaticHuman(psi={self.psi:g}, compliance={self.compliance})"
        kinds = ", ".join(f"{KIND_NAMES[k]}={v}" for k, v in self.by_kind.items())
        return f"StaticHuman(psi={self.psi:g}, compliance={self.compliance}, {kinds})"
