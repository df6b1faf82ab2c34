"""The paper's heuristic robot (Supplementary Algorithm 1), with a fixed intervention style.

It intervenes when, on the robot's own map, the proposed move enters a hole or a cell the robot
believes slippery, or makes the robot's shortest path to the goal more than ``k`` moves longer
than the best move would (at most ``max_path_interventions`` times per round, as the original
capped these at 3). It cedes control to a persistent human: it never intervenes on two turns in
a row, never right after a detection, and never on a detection. The round's rules now enforce
the interruption and detection part for every policy (``RoundParams.cede_after_interruption``
and ``cede_after_detection``, on by default); the heuristic also keeps out of the turn after
its own take-control, which the rules allow, and with the rules off it behaves as before.
"""

from __future__ import annotations

import random
from collections.abc import Mapping
from typing import Any

from backend.domain.actions import InterventionKind, RobotAction
from backend.domain.errors import DomainError
from backend.domain.grid import Layout
from backend.domain.paths import UNREACHABLE, DistanceOracle
from backend.domain.views import RobotView
from backend.policies.base import RobotDecision


class HeuristicPolicy:
    name = "heuristic"

    def __init__(
        self,
        style: RobotAction,
        *,
        k: int = 0,
        max_path_interventions: int | None = 3,
    ) -> None:
        if not style.intervenes:
            raise DomainError("the heuristic's style must be an intervention, not no-assist")
        if k < 0:
            raise DomainError("k must not be negative")
        if max_path_interventions is not None and max_path_interventions < 0:
            raise DomainError("max_path_interventions must be None (no cap) or at least 0")
        self.style = style
        self.k = k
        self.max_path_interventions = max_path_interventions
        self._path_interventions = 0
        self._oracle: DistanceOracle | None = None
        self._oracle_layout: Layout | None = None

    def reset(self) -> None:
        self._path_interventions = 0

    def snapshot(self) -> dict[str, Any]:
        return {"path_interventions": self._path_interventions}

    def restore(self, state: Mapping[str, Any]) -> None:
        count = state.get("path_interventions", 0)
        if not isinstance(count, int) or isinstance(count, bool) or count < 0:
            raise ValueError("path_interventions must be a non-negative integer")
        self._path_interventions = count

    def decide(self, view: RobotView, rng: random.Random) -> RobotDecision:
        reason = self._reason(view)
        if reason is None:
            return RobotDecision(RobotAction.NO_ASSIST)
        if reason == "longer_path":
            self._path_interventions += 1
        return RobotDecision(self.style, {"trigger": reason})

    def _reason(self, view: RobotView) -> str | None:
        action, state = view.human_action, view.state
        if action.is_detect:
            return None
        if state.prev_robot != RobotAction.NO_ASSIST or state.prev_human >= 4:
            return None  # cede: the human persisted, or just used the sensor
        target = view.layout.step_table[state.pos][action.direction]
        if view.layout.holes >> target & 1:
            return "hole"
        if view.believed_slippery >> target & 1:
            return "slippery"
        cap = self.max_path_interventions
        if cap is not None and self._path_interventions >= cap:
            return None
        dist = self._oracle_for(view).distances(view.blocked)
        if dist[state.pos] >= UNREACHABLE:
            return None  # the robot knows no path itself: it has nothing better to offer
        if dist[target] - (dist[state.pos] - 1) > self.k:
            return "longer_path"
        return None

    def _oracle_for(self, view: RobotView) -> DistanceOracle:
        if self._oracle is None or self._oracle_layout is not view.layout:
            self._oracle = DistanceOracle(view.layout)
            self._oracle_layout = view.layout
        return self._oracle

    def describe(self) -> dict[str, Any]:
        return {
            "policy": self.name,
            "style": self.style.name.lower(),
            "intervention": InterventionKind(self.style.kind).name.lower(),
            "explain": self.style.explains,
            "k": self.k,
            "max_path_interventions": self.max_path_interventions,
        }
