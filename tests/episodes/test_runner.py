"""play_round: complete rounds, exact replay, seeded determinism and independent streams."""

from __future__ import annotations

import random
import statistics
from typing import Any

from backend.domain import Game, RobotAction, RobotView, RoundParams, resolve_turn
from backend.episodes import RoundResult, play_round
from backend.humans import BetaSpec, StaticHuman
from backend.map_library import load_maps
from backend.policies import HeuristicPolicy, NoAssistPolicy, RobotDecision

MAPS = load_maps()
PARAMS = RoundParams()


def run(map_name: str, policy: Any, seed: int, psi: float = 0.7) -> RoundResult:
    human = StaticHuman(psi, BetaSpec(60, 40))
    return play_round(MAPS[map_name], human, policy, PARAMS, random.Random(seed))


def test_round_totals_follow_equation_3() -> None:
    result = run("MAP4", HeuristicPolicy(RobotAction.INTERRUPT_EXPLAIN), seed=3)
    final = result.final
    assert result.steps and final.done and not result.truncated
    expected = (PARAMS.max_steps - final.steps - PARAMS.alpha * final.falls
                - PARAMS.rho * final.detections + (PARAMS.kappa if final.reached_goal else 0))
    assert result.score == expected
    assert PARAMS.max_steps + sum(r.outcome.reward.total for r in result.steps) == expected
    assert result.falls == sum(r.outcome.fell for r in result.steps)


def test_logged_actions_replay_exactly() -> None:
    result = run("MAP7", HeuristicPolicy(RobotAction.TAKE_CONTROL), seed=11)
    game = Game(MAPS["MAP7"], PARAMS)
    state = game.initial_state()
    for record in result.steps:
        out = resolve_turn(game, state, int(record.outcome.human_action),
                           int(record.outcome.robot_action))
        assert out == record.outcome
        state = out.after
    assert state == result.final


def test_same_seed_same_round_different_seed_differs() -> None:
    a = run("MAP5", HeuristicPolicy(RobotAction.INTERRUPT), seed=5)
    b = run("MAP5", HeuristicPolicy(RobotAction.INTERRUPT), seed=5)
    assert [r.outcome for r in a.steps] == [r.outcome for r in b.steps]
    others = {tuple(int(r.outcome.human_action) for r in run("MAP5", NoAssistPolicy(), s).steps)
              for s in range(6)}
    assert len(others) > 1


class _GreedyCoinFlipper:
    """Never intervenes but burns robot randomness: must not change the human's choices."""

    name = "coin"

    def reset(self) -> None:
        return None

    def decide(self, view: RobotView, rng: random.Random) -> RobotDecision:
        for _ in range(rng.randrange(1, 50)):
            rng.random()
        return RobotDecision(RobotAction.NO_ASSIST)

    def describe(self) -> dict[str, Any]:
        return {"policy": self.name}


def test_robot_randomness_does_not_change_the_human() -> None:
    plain = run("MAP10", NoAssistPolicy(), seed=9)
    noisy = run("MAP10", _GreedyCoinFlipper(), seed=9)
    assert [r.outcome for r in plain.steps] == [r.outcome for r in noisy.steps]


class _AlwaysInterrupt:
    name = "always"

    def reset(self) -> None:
        return None

    def decide(self, view: RobotView, rng: random.Random) -> RobotDecision:
        return RobotDecision(RobotAction.INTERRUPT)

    def describe(self) -> dict[str, Any]:
        return {"policy": self.name}


def test_max_turns_guards_rounds_that_use_no_steps() -> None:
    # the paper's intervention rules off: under them every second interruption is a move
    params = RoundParams(interruption_steps=0, detection_steps=0,
                         cede_after_interruption=False, cede_after_detection=False)
    human = StaticHuman(0.7, 0.5)
    result = play_round(MAPS["SMALL1"], human, _AlwaysInterrupt(), params, random.Random(0),
                        max_turns=25)
    assert result.truncated and len(result.steps) == 25 and result.final.steps == 0


def test_heuristic_prevents_falls_compared_with_no_assist() -> None:
    seeds = range(8)
    maps = ["MAP4", "MAP5", "MAP7", "MAP10", "MAP12"]
    falls_none = [run(m, NoAssistPolicy(), s).falls for m in maps for s in seeds]
    falls_heur = [run(m, HeuristicPolicy(RobotAction.INTERRUPT), s).falls
                  for m in maps for s in seeds]
    assert statistics.mean(falls_heur) < statistics.mean(falls_none)
    heur = run("MAP4", HeuristicPolicy(RobotAction.INTERRUPT), 1)
    assert heur.interventions > 0 and heur.compliance_rate is not None
