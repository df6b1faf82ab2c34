"""Small hand-built maps and turn helpers shared by the simulated-human tests."""

from __future__ import annotations

import random

from backend.domain import (
    Direction,
    Game,
    GridMap,
    HumanAction,
    HumanView,
    RobotAction,
    RoundParams,
    WorldState,
    classify_response,
    human_view,
    mask_of,
)
from backend.domain.actions import HumanResponse
from backend.humans import HumanModel

UP, RIGHT, DOWN, LEFT = (HumanAction.move(d) for d in Direction)

#  B X F G     X (cell 1) is truly slippery; the straight route is 3 moves,
#  F F F F     the detour below it 5.
#  F F F F
def lake(*, human_errors: int = 0, robot_errors: int = 0, name: str = "lake") -> GridMap:
    return GridMap.build(name=name, n_rows=3, n_cols=4, start=0, goal=3, holes=0,
                         slippery=mask_of([1]), human_errors=human_errors,
                         robot_errors=robot_errors)


#  B F F F
#  F H S F
#  F F F F
#  S F H G
def pond() -> GridMap:
    return GridMap.build(name="pond", n_rows=4, n_cols=4, start=0, goal=15,
                         holes=mask_of([5, 14]), slippery=mask_of([6, 12]),
                         human_errors=mask_of([6]), robot_errors=mask_of([12]))


def game(grid: GridMap, params: RoundParams | None = None) -> Game:
    return Game(grid, params)


def after(g: Game, *turns: tuple[HumanAction, RobotAction]) -> WorldState:
    s = g.initial_state()
    for human, robot in turns:
        s, _ = g.step(s, int(human), int(robot))
    return s


def view_after(g: Game, *turns: tuple[HumanAction, RobotAction]) -> HumanView:
    return human_view(g, after(g, *turns))


def response(view: HumanView, action: HumanAction) -> HumanResponse:
    prev_human = int(view.last_human) if view.last_human is not None else -1
    direction = int(view.last_robot_direction) if view.last_robot_direction is not None else -1
    return classify_response(int(view.last_robot), prev_human, direction, int(action))


def responses(model: HumanModel, view: HumanView, n: int, seed: int = 7) -> list[HumanAction]:
    rng = random.Random(seed)
    return [model.act(view, rng) for _ in range(n)]


def play(model: HumanModel, g: Game, rng: random.Random,
         robot: RobotAction = RobotAction.NO_ASSIST) -> list[WorldState]:
    """A whole round with a fixed robot answer; returns the states visited."""
    s = g.initial_state()
    states = [s]
    while not s.done:
        action = model.act(human_view(g, s), rng)
        s, _ = g.step(s, int(action), int(robot))
        states.append(s)
    return states
