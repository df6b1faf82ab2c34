"""The interface every simulated human implements.

A model sees only a ``HumanView`` (its own beliefs, never the hidden map) and draws all of its
randomness from the ``random.Random`` it is handed, so a seeded episode replays exactly.
"""

from __future__ import annotations

import random
from typing import Protocol, runtime_checkable

from backend.domain.actions import HumanAction
from backend.domain.views import HumanView


@runtime_checkable
class HumanModel(Protocol):
    def act(self, view: HumanView, rng: random.Random) -> HumanAction:
        """The human's next proposal; always one of ``view.legal_actions``."""
        ...

    def reset(self) -> None:
        """Forget everything learned during an episode (a no-op for static models)."""
        ...

    def describe(self) -> dict[str, object]:
        """The model's parameters, JSON-ready, for run logs."""
        ...
