"""Property tests: any legal play keeps the state valid and the score equal to Equation 3."""

from __future__ import annotations

from hypothesis import assume, given, settings
from hypothesis import strategies as st

from backend.domain import (
    UNREACHABLE,
    DistanceOracle,
    Game,
    GridMap,
    RobotAction,
    RoundParams,
    resolve_turn,
)


@st.composite
def grids(draw: st.DrawFn) -> GridMap:
    n_rows = draw(st.integers(2, 5))
    n_cols = draw(st.integers(2, 5))
    size = n_rows * n_cols
    start, goal = 0, size - 1
    inner = list(range(1, size - 1))
    kinds = draw(st.lists(st.sampled_from("FFFHS"), min_size=len(inner), max_size=len(inner)))
    holes = sum(1 << c for c, k in zip(inner, kinds, strict=True) if k == "H")
    slippery = sum(1 << c for c, k in zip(inner, kinds, strict=True) if k == "S")
    free = [c for c, k in zip(inner, kinds, strict=True) if k != "H"]
    h_err = draw(st.lists(st.sampled_from(free), unique=True, max_size=3)) if free else []
    r_err = draw(st.lists(st.sampled_from(free), unique=True, max_size=3)) if free else []
    grid = GridMap.build(
        name="prop", n_rows=n_rows, n_cols=n_cols, start=start, goal=goal, holes=holes,
        slippery=slippery, human_errors=sum(1 << c for c in h_err),
        robot_errors=sum(1 << c for c in r_err),
    )
    dist = DistanceOracle(grid.layout).distances(holes | slippery)
    assume(dist[start] < UNREACHABLE)
    return grid


params_strategy = st.builds(
    RoundParams,
    max_steps=st.integers(1, 40),
    alpha=st.sampled_from([0.0, 10.0, 3.5]),
    rho=st.sampled_from([0.0, 2.0]),
    kappa=st.sampled_from([0.0, 30.0]),
    detection_steps=st.integers(0, 3),
    interruption_steps=st.integers(0, 2),
    sensor_limit=st.one_of(st.none(), st.integers(0, 4)),
)


@settings(max_examples=300, deadline=None)
@given(grid=grids(), params=params_strategy, data=st.data())
def test_random_legal_play_keeps_state_valid(grid: GridMap, params: RoundParams,
                                             data: st.DataObject) -> None:
    game = Game(grid, params)
    lay = grid.layout
    state = game.initial_state()
    total = 0.0
    falls = 0
    for _ in range(60):
        if state.done:
            break
        legal = game.legal_human_actions(state)
        assert legal, "a running round always offers a legal action"
        human = data.draw(st.sampled_from(legal))
        robot = data.draw(st.sampled_from(list(RobotAction)))
        out = resolve_turn(game, state, human, robot)
        new = out.after
        total += out.reward.total
        falls += out.fell
        # position is on the grid and never on a hole or slippery cell
        assert 0 <= new.pos < lay.size
        assert not (lay.holes | grid.slippery) >> new.pos & 1
        # knowledge only grows; visited cells are revealed; the position is revealed
        for field in ("human_seen", "robot_seen", "revealed", "visited"):
            assert getattr(new, field) & getattr(state, field) == getattr(state, field)
        assert new.visited & ~new.revealed == 0
        assert new.revealed >> new.pos & 1
        # revealed cells are believed correctly by both agents
        for believed in (game.human_believed(new), game.robot_believed(new)):
            assert believed & new.revealed == grid.slippery & new.revealed
            assert believed & lay.holes == 0
        # budgets
        assert new.steps <= params.max_steps
        if params.sensor_limit is not None:
            assert new.detections <= params.sensor_limit
        assert new.done == (new.reached_goal or new.steps >= params.max_steps)
        if new.reached_goal:
            assert new.pos == lay.goal
        state = new
    assert state.falls == falls
    expected = (params.max_steps - state.steps - params.alpha * state.falls
                - params.rho * state.detections + (params.kappa if state.reached_goal else 0))
    assert game.score(state) == expected
    assert abs(params.max_steps + total - expected) < 1e-9


@settings(max_examples=200, deadline=None)
@given(grid=grids(), data=st.data())
def test_fast_step_agrees_with_resolved_turn(grid: GridMap, data: st.DataObject) -> None:
    game = Game(grid, RoundParams(max_steps=30))
    state = game.initial_state()
    while not state.done:
        human = data.draw(st.sampled_from(game.legal_human_actions(state)))
        robot = data.draw(st.sampled_from(list(RobotAction)))
        fast, reward = game.step(state, human, robot)
        out = resolve_turn(game, state, human, robot)
        assert fast == out.after and reward == out.reward.total
        state = fast


@settings(max_examples=200, deadline=None)
@given(grid=grids(), blocked_bits=st.integers(0, (1 << 25) - 1))
def test_distance_maps_are_consistent(grid: GridMap, blocked_bits: int) -> None:
    lay = grid.layout
    blocked = blocked_bits & ((1 << lay.size) - 1) & ~(1 << lay.goal)
    oracle = DistanceOracle(lay)
    dist = oracle.distances(blocked)
    assert dist[lay.goal] == 0
    for cell in range(lay.size):
        if dist[cell] >= UNREACHABLE or cell == lay.goal:
            continue
        assert not blocked >> cell & 1
        best = min(dist[n] for n in lay.neighbours(cell))
        assert dist[cell] == best + 1  # Bellman consistency
        path = oracle.path(cell, blocked)
        assert len(path) == dist[cell] + 1 and path[-1] == lay.goal
