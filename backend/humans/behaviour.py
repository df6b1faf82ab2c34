"""Turn-by-turn behaviour shared by the static and dynamic simulated humans.

Each turn is either a free move (the robot did not intervene on the previous turn) or a response
to the previous intervention. A response follows the original implementation's single draw
``u ~ U(0, 1)`` against the turn's compliance probability p:

* ``u < p``: comply, i.e. any planner move except the opposing one;
* ``p <= u < p + detect_share * (1 - p)``: refuse by using the sensor (``detect_share = 0.5``
  gives the original's ``0.5 + 0.5 p`` threshold);
* otherwise refuse by opposing: repeat the interrupted move, or move back after a take-control.

What counts as complying or opposing matches ``classify_response`` in the domain, so the
robot's belief update and these models agree on every label.
"""

from __future__ import annotations

import random
from abc import ABC, abstractmethod

from backend.domain.actions import HumanAction, InterventionKind
from backend.domain.grid import Direction, GridMap
from backend.domain.views import HumanView
from backend.humans.compliance import check_unit
from backend.humans.planner import (
    DEFAULT_RANDOM_MOVES,
    KnowledgePlanner,
    can_detect,
    legal_moves,
)


class ResponsiveHuman(ABC):
    """Base class: subclasses supply the per-turn compliance probability and may observe each
    view (``_observe``) and their own choice (``_chose``) to keep state."""

    def __init__(
        self,
        psi: float,
        *,
        detect_share: float = 0.5,
        spontaneous_detect: float = 0.0,
        oracle_map: GridMap | None = None,
        random_moves: str = DEFAULT_RANDOM_MOVES,
    ) -> None:
        self.psi = check_unit("psi", psi)
        self.detect_share = check_unit("detect_share", detect_share)
        self.spontaneous_detect = check_unit("spontaneous_detect", spontaneous_detect)
        self.oracle_map = oracle_map
        self.planner = KnowledgePlanner(self.psi, oracle_map, random_moves=random_moves)

    @property
    def random_moves(self) -> str:
        """``"safe"`` or ``"any"``: what an epsilon move may enter (``backend.humans.planner``)."""
        return self.planner.random_moves

    # --- the HumanModel interface ------------------------------------------------------
    def act(self, view: HumanView, rng: random.Random) -> HumanAction:
        if not view.legal_actions:
            raise ValueError("the human cannot act: the round is over")
        self._observe(view)
        if view.was_intervened and view.last_human is not None:
            action, complied = self._respond(view, rng)
        else:
            action, complied = self._free_turn(view, rng), False
        self._chose(view, action, complied)
        return action

    def reset(self) -> None:
        """Static models keep no episode state."""
        return None  # a hook: subclasses override it when they keep state

    def describe(self) -> dict[str, object]:
        return {
            "psi": self.psi,
            "detect_share": self.detect_share,
            "spontaneous_detect": self.spontaneous_detect,
            "oracle_map": self.oracle_map.name if self.oracle_map is not None else None,
            "random_moves": self.random_moves,
        }

    # --- hooks -------------------------------------------------------------------------
    @abstractmethod
    def _compliance(self, view: HumanView, rng: random.Random) -> float:
        """This turn's probability of complying with the previous intervention."""

    def _observe(self, view: HumanView) -> None:
        """Called first in every ``act``, before any randomness is drawn."""
        return None  # a hook: subclasses override it when they keep state

    def _chose(self, view: HumanView, action: HumanAction, complied: bool) -> None:
        """Called last in every ``act`` with the chosen action."""
        return None  # a hook: subclasses override it when they keep state

    # --- turn logic --------------------------------------------------------------------
    def _free_turn(self, view: HumanView, rng: random.Random) -> HumanAction:
        direction = self.planner.move(view, rng)
        # Only draw when the option is on, so the default consumes the paper model's stream.
        if (self.spontaneous_detect > 0.0 and self._worth_detecting(view, direction)
                and rng.random() < self.spontaneous_detect):
            return HumanAction.detect(direction)
        return HumanAction.move(direction)

    def _respond(self, view: HumanView, rng: random.Random) -> tuple[HumanAction, bool]:
        p = self._compliance(view, rng)
        u = rng.random()
        opposing = self._opposing(view)
        if u >= p:
            if u < p + self.detect_share * (1.0 - p):
                detection = self._refusal_detection(view, rng)
                if detection is not None:
                    return detection, False
            if opposing is not None and HumanAction.move(opposing) in view.legal_actions:
                return HumanAction.move(opposing), False
            # Opposing is impossible only when the move back leaves the grid (a take-control
            # that ended in a fall and a restart); the human then simply moves on.
        # complying is doing something else, unless everything else is a hole (then the
        # planner's move is the stopped one again, which the rules count as a refusal)
        direction = self.planner.move(view, rng, exclude=opposing)
        return HumanAction.move(direction), direction != opposing

    @staticmethod
    def _opposing(view: HumanView) -> Direction | None:
        """The move that would undo the robot's last intervention."""
        if view.last_robot.kind is InterventionKind.INTERRUPT:
            return view.last_human.direction if view.last_human is not None else None
        if view.last_robot_direction is not None:
            return view.last_robot_direction.opposite
        return None

    def _refusal_detection(self, view: HumanView, rng: random.Random) -> HumanAction | None:
        """Sense the cell the human is about to enter: after an interruption, the cell it was
        stopped from entering; after a take-control, its own planner's preferred next cell
        that is still unknown. None when no such detection is possible (then it opposes)."""
        if view.last_robot.kind is InterventionKind.INTERRUPT:
            assert view.last_human is not None  # _respond only runs after a human move
            candidates = [view.last_human.direction]
        else:
            candidates = self.planner.ranked(view, rng, legal_moves(view))
        for direction in candidates:
            if self._worth_detecting(view, direction):
                return HumanAction.detect(direction)
        return None

    @staticmethod
    def _worth_detecting(view: HumanView, direction: Direction) -> bool:
        """A legal detection of a cell whose truth is still unknown (holes are always known)."""
        target = view.layout.step_table[view.pos][direction]
        if target < 0 or not can_detect(view, direction):
            return False
        return not ((view.revealed | view.layout.holes) >> target & 1)
