"""``play_round``: a human model and a robot policy play one round on one map.

Randomness: the caller's generator seeds two independent child streams, one for the human and
one for the robot, so changing how much randomness a policy uses never changes what the human
would have done. Replaying a round needs only its map, parameters, models and seed.
"""

from __future__ import annotations

import random
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol

from backend.domain.actions import HumanAction, RobotAction
from backend.domain.grid import GridMap
from backend.domain.rules import Game, RoundParams, WorldState
from backend.domain.turns import TurnOutcome, resolve_turn
from backend.domain.views import HumanView, human_view, robot_view
from backend.policies.base import RobotPolicy


class HumanActor(Protocol):
    def reset(self) -> None: ...

    def act(self, view: HumanView, rng: random.Random) -> HumanAction: ...


@dataclass(frozen=True)
class StepRecord:
    index: int
    outcome: TurnOutcome
    decision_info: Mapping[str, Any]
    decision_seconds: float


@dataclass(frozen=True)
class RoundResult:
    map_name: str
    params: RoundParams
    steps: tuple[StepRecord, ...]
    final: WorldState
    score: float  # Equation 3
    truncated: bool  # stopped by max_turns before the round ended

    @property
    def reached_goal(self) -> bool:
        return self.final.reached_goal

    @property
    def falls(self) -> int:
        return self.final.falls

    @property
    def detections(self) -> int:
        return self.final.detections

    @property
    def steps_used(self) -> int:
        return self.final.steps

    @property
    def interventions(self) -> int:
        return sum(1 for r in self.steps if r.outcome.effective_robot_action.intervenes)

    @property
    def compliance_rate(self) -> float | None:
        """Share of responses to interventions that complied (None if there were none)."""
        answered = [r.outcome.response for r in self.steps if r.outcome.response != 0]
        if not answered:
            return None
        return sum(1 for resp in answered if resp.complied) / len(answered)


def play_round(
    grid: GridMap,
    human: HumanActor,
    robot: RobotPolicy,
    params: RoundParams,
    rng: random.Random,
    *,
    max_turns: int | None = None,
) -> RoundResult:
    """Play one round to the goal or to ``max_steps``. ``max_turns`` (default
    ``4 * max_steps``) guards against rounds that never use steps (e.g. free interruptions)."""
    game = Game(grid, params)
    human_rng = random.Random(rng.getrandbits(64))
    robot_rng = random.Random(rng.getrandbits(64))
    human.reset()
    robot.reset()
    limit = max_turns if max_turns is not None else 4 * params.max_steps
    state = game.initial_state()
    records: list[StepRecord] = []
    while not state.done and len(records) < limit:
        proposal = human.act(human_view(game, state), human_rng)
        started = time.perf_counter()
        decision = robot.decide(robot_view(game, state, proposal), robot_rng)
        elapsed = time.perf_counter() - started
        outcome = resolve_turn(game, state, int(proposal), int(RobotAction(decision.action)))
        records.append(StepRecord(len(records), outcome, decision.info, elapsed))
        state = outcome.after
    return RoundResult(
        map_name=grid.name,
        params=params,
        steps=tuple(records),
        final=state,
        score=game.score(state),
        truncated=not state.done,
    )
