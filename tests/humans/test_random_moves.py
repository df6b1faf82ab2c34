"""What an epsilon move may be: "safe" (default) avoids what the human can see is dangerous,
"any" is the earlier literal mover and must replay it draw for draw."""

from __future__ import annotations

import random
from collections import Counter
from collections.abc import Callable

import pytest

from backend.domain import (
    Game,
    GridMap,
    HumanAction,
    RobotAction,
    RoundParams,
    human_view,
    mask_of,
    resolve_turn,
)
from backend.domain.grid import Direction
from backend.domain.paths import UNREACHABLE, DistanceOracle
from backend.domain.views import HumanView
from backend.humans import BetaSpec, DynamicHuman, DynamicRules, KnowledgePlanner, StaticHuman
from backend.humans.behaviour import ResponsiveHuman
from backend.humans.planner import legal_moves
from backend.map_library import load_maps
from tests.humans.helpers import DOWN, RIGHT, view_after

MAPS = load_maps()
SIMULATION_MAPS = ("MAP4", "MAP5", "MAP7", "MAP10", "MAP12")
NA = RobotAction.NO_ASSIST


def _target(view: HumanView, direction: Direction) -> int:
    return view.layout.step_table[view.pos][direction]


def _dangerous(view: HumanView, direction: Direction) -> bool:
    """A hole (always visible) or a cell the human believes slippery."""
    return bool((view.layout.holes | view.believed_slippery) >> _target(view, direction) & 1)


def _turns(human: ResponsiveHuman, grid: GridMap, seeds: range,
           robot: Callable[[random.Random], RobotAction] = lambda _: NA,
           ) -> list[tuple[HumanView, HumanAction]]:
    """Every (view, action) of whole rounds, one round per seed."""
    game = Game(grid, RoundParams(max_steps=80))
    out = []
    for seed in seeds:
        rng, robot_rng = random.Random(seed), random.Random(-seed - 1)
        human.reset()
        state = game.initial_state()
        while not state.done:
            view = human_view(game, state)
            action = human.act(view, rng)
            out.append((view, action))
            state, _ = game.step(state, int(action), int(robot(robot_rng)))
    return out


@pytest.mark.parametrize("map_name", SIMULATION_MAPS)
def test_random_moves_never_enter_visible_danger_when_another_move_exists(
        map_name: str) -> None:
    # psi = 0: every move is a random one
    turns = _turns(StaticHuman(0.0, 0.5), MAPS[map_name], range(15))
    avoidable = [(v, a) for v, a in turns
                 if any(not _dangerous(v, d) for d in legal_moves(v))]
    assert len(avoidable) > 500
    assert [(v.pos, a) for v, a in avoidable if _dangerous(v, a.direction)] == []
    # the same walk with the literal mover does step into danger: the check above can fail
    literal = _turns(StaticHuman(0.0, 0.5, random_moves="any"), MAPS[map_name], range(15))
    assert any(_dangerous(v, a.direction) for v, a in literal)


@pytest.mark.parametrize("map_name", SIMULATION_MAPS)
def test_a_mixed_human_enters_danger_only_where_its_knowledge_leaves_no_path(
        map_name: str) -> None:
    """The greedy branch steps on a believed-slippery cell only when its knowledge cuts it off
    from the goal (it then avoids holes only); the random branch never does."""
    grid = MAPS[map_name]
    oracle = DistanceOracle(grid.layout)
    turns = _turns(StaticHuman(0.3, 0.5), grid, range(15))
    entered = [(v, a) for v, a in turns if _dangerous(v, a.direction)
               and any(not _dangerous(v, d) for d in legal_moves(v))]
    assert not any(grid.layout.holes >> _target(v, a.direction) & 1 for v, a in entered)
    cut_off = [oracle.distances(grid.layout.holes | v.believed_slippery)[v.pos] >= UNREACHABLE
               for v, _ in entered]
    assert all(cut_off), [v.pos for v, _ in entered]


def _greedy_moves(view: HumanView, oracle: DistanceOracle) -> set[Direction]:
    """The moves the (safe) greedy branch may choose (all shortest-path ties): on its
    knowledge, else across the fewest cells it only believes slippery."""
    options = legal_moves(view)
    row = view.layout.step_table[view.pos]
    own = view.layout.holes | view.believed_slippery
    known = view.layout.holes | (view.revealed & own)
    for dist in (oracle.distances(own), oracle.distances_crossing_fewest(known, own & ~known)):
        best = min(dist[row[d]] for d in options)
        if best < UNREACHABLE:
            return {d for d in options if dist[row[d]] == best}
    return set(options)


@pytest.mark.parametrize("psi", [0.8, 0.5, 0.2])
def test_non_greedy_moves_come_at_the_epsilon_rate(psi: float) -> None:
    """A random move is non-greedy with chance |safe - greedy| / |safe|, so the observed
    non-greedy moves estimate epsilon: it must come out near 1 - psi, as for the literal
    mover (the safe mover still errs, only not into visible danger)."""
    grid = MAPS["MAP4"]
    oracle = DistanceOracle(grid.layout)
    expected = observed = 0.0
    for view, action in _turns(StaticHuman(psi, 0.5), grid, range(40)):
        options = legal_moves(view)
        safe = [d for d in options if not _dangerous(view, d)] or options
        greedy = _greedy_moves(view, oracle)
        expected += len(set(safe) - greedy) / len(safe)
        observed += action.direction not in greedy
    assert expected > 300  # enough turns with a non-greedy option for a tight estimate
    assert observed / expected == pytest.approx(1.0 - psi, abs=0.06)


def test_a_cell_whose_every_exit_is_dangerous_still_moves() -> None:
    #  B H F      right of the start is a hole, below it a cell the human wrongly
    #  X F F      believes slippery (a false positive): both exits look dangerous
    #  F F G
    grid = GridMap.build(name="cornered", n_rows=3, n_cols=3, start=0, goal=8,
                         holes=mask_of([1]), slippery=0, human_errors=mask_of([3]))
    view = view_after(Game(grid))
    assert all(_dangerous(view, d) for d in legal_moves(view))
    rng = random.Random(4)
    seen = Counter(StaticHuman(0.0, 0.5).act(view, rng) for _ in range(400))
    assert set(seen) == {DOWN}  # never into the hole it can see; the doubtful cell will do
    literal = Counter(StaticHuman(0.0, 0.5, random_moves="any").act(view, rng)
                      for _ in range(400))
    assert set(literal) == {RIGHT, DOWN}  # the literal mover: any legal move
    assert 150 < literal[RIGHT] < 250


def test_told_to_do_something_else_where_only_holes_are_left_a_human_goes_on() -> None:
    #  B F F      the robot stopped a move right from the start; the only other move
    #  H F F      (down) enters a hole: a compliant human does not step into it
    #  F F G
    grid = GridMap.build(name="pocket", n_rows=3, n_cols=3, start=0, goal=8,
                         holes=mask_of([3]), slippery=0)
    game = Game(grid)
    stopped = resolve_turn(game, game.initial_state(), int(RIGHT),
                           int(RobotAction.INTERRUPT)).after
    view = human_view(game, stopped)
    rng = random.Random(5)
    for human in (StaticHuman(0.7, 1.0), StaticHuman(0.0, 1.0)):  # always complies
        chosen = {human.act(view, rng) for _ in range(200)}
        assert chosen == {RIGHT}


def test_with_oracle_map_random_moves_avoid_what_the_greedy_branch_avoids() -> None:
    #  B S F      cell 1 is slippery but looks safe to the human (a false negative); cell 3
    #  F F F      looks slippery but is safe (a false positive). The oracle human plans on
    #  F F G      the truth, so its random moves avoid 1 and may enter 3.
    grid = GridMap.build(name="swapped", n_rows=3, n_cols=3, start=0, goal=8, holes=0,
                         slippery=mask_of([1]), human_errors=mask_of([1, 3]))
    view = view_after(Game(grid))
    assert view.believed_slippery == mask_of([3])
    rng = random.Random(2)
    oracle_human = StaticHuman(0.0, 0.5, oracle_map=grid)
    assert {oracle_human.act(view, rng) for _ in range(100)} == {DOWN}
    own = StaticHuman(0.0, 0.5)
    assert {own.act(view, rng) for _ in range(100)} == {RIGHT}


class _EarlierPlanner(KnowledgePlanner):
    """This module's move before random moves could be safe, copied verbatim: the reference
    the "any" option must match draw for draw."""

    def move(self, view: HumanView, rng: random.Random,
             exclude: Direction | None = None) -> Direction:
        if rng.random() < self.epsilon:
            moves = legal_moves(view)
            options = [d for d in moves if d != exclude] or moves
            return options[rng.randrange(len(options))]
        return self.greedy(view, rng, exclude)


def _random_robot(rng: random.Random) -> RobotAction:
    return rng.choice(list(RobotAction))


@pytest.mark.parametrize("kind", ["static", "dynamic"])
def test_any_replays_the_earlier_mover_exactly(kind: str) -> None:
    def build(random_moves: str) -> ResponsiveHuman:
        if kind == "static":
            return StaticHuman(0.4, BetaSpec(60, 40), random_moves=random_moves)
        return DynamicHuman(0.4, BetaSpec(50, 50), DynamicRules.outcome_driven(),
                            random_moves=random_moves)

    reference = build("any")
    reference.planner = _EarlierPlanner(reference.psi, random_moves="any")
    seeds = range(8)
    for map_name in ("MAP4", "MAP10"):
        grid = MAPS[map_name]
        # random robot answers: responses (with their excluded opposing move) are replayed too
        earlier = [a for _, a in _turns(reference, grid, seeds, _random_robot)]
        assert [a for _, a in _turns(build("any"), grid, seeds, _random_robot)] == earlier
        # and the scenario is one where the default differs, so the comparison means something
        assert [a for _, a in _turns(build("safe"), grid, seeds, _random_robot)] != earlier


def test_the_option_is_recorded_and_checked() -> None:
    assert StaticHuman(0.7, 0.5).describe()["random_moves"] == "safe"
    dynamic = DynamicHuman(0.7, BetaSpec(50, 50), DynamicRules.outcome_driven(),
                           random_moves="any")
    assert dynamic.describe()["random_moves"] == "any" and dynamic.random_moves == "any"
    with pytest.raises(ValueError, match=r"random_moves must be 'safe'.*got 'literal'"):
        DynamicHuman(0.7, BetaSpec(50, 50), DynamicRules.outcome_driven(),
                     random_moves="literal")


def test_a_human_who_fell_into_the_only_other_cell_does_not_comply_into_it_again() -> None:
    #  B F F      the team fell into the slippery cell below the start; then the robot stops
    #  S F F      a move right: down is the only other move and the human knows it is
    #  F F G      slippery, so it goes on to the right
    grid = GridMap.build(name="fallen", n_rows=3, n_cols=3, start=0, goal=8, holes=0,
                         slippery=mask_of([3]))
    game = Game(grid)
    fell = resolve_turn(game, game.initial_state(), int(DOWN), int(RobotAction.NO_ASSIST))
    assert fell.fell and fell.after.pos == 0
    stopped = resolve_turn(game, fell.after, int(RIGHT), int(RobotAction.INTERRUPT)).after
    rng = random.Random(6)
    human = StaticHuman(0.7, 1.0)
    assert {human.act(human_view(game, stopped), rng) for _ in range(200)} == {RIGHT}
