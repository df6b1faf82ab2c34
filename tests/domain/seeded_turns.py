"""Seeded turns across the shipped maps, for the audits of the robot's own move and of its
explanations: random walks through the rules with random human actions (moves and sensor
checks) and random robot answers, so the team also goes where the robot's take-control moves
lead it (and into the states where the robot believes the goal cut off)."""

from __future__ import annotations

import random
from collections.abc import Iterator
from dataclasses import dataclass
from functools import cache

from backend.domain import (
    UNREACHABLE,
    Game,
    GridMap,
    RobotAction,
    RoundParams,
    TurnOutcome,
    resolve_turn,
)
from backend.domain.rules import WorldState
from backend.map_library import load_maps

WALKS_PER_MAP = 24


@cache
def shipped_maps() -> tuple[GridMap, ...]:
    """Every map in maps/, in name order."""
    return tuple(grid for _, grid in sorted(load_maps().items()))


def seeded_states(params: RoundParams | None = None,
                  walks: int = WALKS_PER_MAP) -> Iterator[tuple[Game, WorldState]]:
    """Every state of ``walks`` seeded walks on every shipped map."""
    for index, grid in enumerate(shipped_maps()):
        game = Game(grid, params)
        for seed in range(walks):
            rng = random.Random(1000 * index + seed)
            state = game.initial_state()
            while not state.done:
                yield game, state
                human = rng.choice(game.legal_human_actions(state))
                state, _ = game.step(state, int(human), rng.randrange(len(RobotAction)))


@dataclass(frozen=True)
class SeededTurn:
    game: Game
    outcome: TurnOutcome


@cache
def seeded_turns(walks: int = WALKS_PER_MAP) -> tuple[SeededTurn, ...]:
    """Every turn of ``walks`` seeded walks on every shipped map, resolved as the server
    resolves a participant's turn (the robot's answer drawn at random)."""
    out: list[SeededTurn] = []
    for index, grid in enumerate(shipped_maps()):
        game = Game(grid)
        for seed in range(walks):
            rng = random.Random(1000 * index + seed)
            state = game.initial_state()
            while not state.done:
                human = rng.choice(game.legal_human_actions(state))
                outcome = resolve_turn(game, state, int(human),
                                       rng.randrange(len(RobotAction)))
                out.append(SeededTurn(game, outcome))
                state = outcome.after
    return tuple(out)


@cache
def cut_off_turns(walks: int = WALKS_PER_MAP) -> tuple[SeededTurn, ...]:
    """In every seeded state where the robot believes the goal cut off (few in random play),
    every proposed move answered by every intervention: the turns where its take-control way
    crosses cells it believes slippery."""
    out: list[SeededTurn] = []
    for game, state in seeded_states(walks=walks):
        blocked = game.layout.holes | game.robot_believed(state)
        if game.oracle.distances(blocked)[state.pos] < UNREACHABLE:
            continue
        for human in game.legal_human_actions(state):
            if human.is_detect:
                continue
            for robot in RobotAction:
                if robot is not RobotAction.NO_ASSIST:
                    out.append(SeededTurn(game, resolve_turn(game, state, int(human),
                                                             int(robot))))
    return tuple(out)
