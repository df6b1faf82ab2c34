"""Expertise: psi=1 plans shortest paths on its own knowledge, psi=0 walks at random."""

from __future__ import annotations

import random
from collections import Counter

import pytest

from backend.domain import Game, GridMap, HumanAction, RobotAction, RoundParams, human_view, mask_of
from backend.domain.paths import DistanceOracle
from backend.humans import StaticHuman
from tests.humans.helpers import DOWN, LEFT, RIGHT, UP, lake, play, pond, view_after

NA = RobotAction.NO_ASSIST


def test_expert_avoids_the_slippery_cell_it_can_see() -> None:
    g = Game(lake())
    human = StaticHuman(1.0, 0.5)
    assert human.act(view_after(g), random.Random(0)) is DOWN
    states = play(human, g, random.Random(0))
    final = states[-1]
    assert final.reached_goal and final.falls == 0
    assert final.steps == 5  # the detour is the shortest safe path


def test_expert_uses_its_own_knowledge_not_the_truth() -> None:
    # cell 1 is slippery but the human perceives it as safe (a false negative)
    g = Game(lake(human_errors=mask_of([1])))
    human = StaticHuman(1.0, 0.5)
    first = human.act(view_after(g), random.Random(0))
    assert first is RIGHT
    s, _ = g.step(g.initial_state(), int(first), int(NA))
    assert s.prev_fell and s.pos == 0
    # the fall revealed the cell, so the human now routes around it
    assert human.act(human_view(g, s), random.Random(0)) is DOWN
    final = play(human, g, random.Random(1))[-1]
    assert final.reached_goal and final.falls == 1 and final.steps == 1 + 5


def test_oracle_option_plans_on_the_true_map() -> None:
    grid = lake(human_errors=mask_of([1]))
    g = Game(grid)
    human = StaticHuman(1.0, 0.5, oracle_map=grid)
    assert human.act(view_after(g), random.Random(0)) is DOWN
    final = play(human, g, random.Random(0))[-1]
    assert final.reached_goal and final.falls == 0 and final.steps == 5
    assert human.describe()["oracle_map"] == "lake"


@pytest.mark.parametrize("psi", [1.0, 0.0])  # the greedy and the safe random branch
def test_oracle_map_must_match_the_layout(psi: float) -> None:
    human = StaticHuman(psi, 0.5, oracle_map=pond())
    with pytest.raises(ValueError, match="does not match"):
        human.act(view_after(Game(lake())), random.Random(0))


def test_expert_path_length_equals_shortest_path_on_its_knowledge() -> None:
    grid = pond()
    g = Game(grid)
    oracle = DistanceOracle(grid.layout)
    for seed in range(20):
        rng = random.Random(seed)
        human = StaticHuman(1.0, 0.5)
        s = g.initial_state()
        while not s.done:
            view = human_view(g, s)
            blocked = grid.layout.holes | view.believed_slippery
            before = oracle.distances(blocked)[s.pos]
            action = human.act(view, rng)
            assert not action.is_detect
            nxt = grid.layout.neighbour(s.pos, action.direction)
            assert oracle.distances(blocked)[nxt] == before - 1  # always a shortest-path step
            s, _ = g.step(s, int(action), int(NA))
        assert s.reached_goal


def test_ties_are_broken_at_random() -> None:
    grid = GridMap.build(name="open", n_rows=3, n_cols=3, start=0, goal=8, holes=0,
                                 slippery=0)
    view = view_after(Game(grid))
    human = StaticHuman(1.0, 0.5)
    rng = random.Random(3)
    seen = Counter(human.act(view, rng) for _ in range(400))
    assert set(seen) == {RIGHT, DOWN}
    assert 150 < seen[RIGHT] < 250


def test_no_path_on_own_knowledge_falls_back_to_avoiding_only_holes() -> None:
    # the human wrongly believes both exits of the start are slippery
    grid = GridMap.build(name="walled", n_rows=2, n_cols=3, start=0, goal=5, holes=0,
                              slippery=0, human_errors=mask_of([1, 3]))
    view = view_after(Game(grid))
    assert view.believed_slippery == mask_of([1, 3])
    rng = random.Random(0)
    assert {StaticHuman(1.0, 0.5).act(view, rng) for _ in range(50)} == {RIGHT, DOWN}


# from cell 5 of the lake all four moves are legal and UP enters the known slippery cell 1
@pytest.mark.parametrize(("random_moves", "moves", "chi2_limit"),
                         [("any", (UP, RIGHT, DOWN, LEFT), 16.27),  # 3 dof, p = 0.001
                          ("safe", (RIGHT, DOWN, LEFT), 13.82)])  # 2 dof, p = 0.001
def test_novice_moves_uniformly_at_random(
        random_moves: str, moves: tuple[HumanAction, ...], chi2_limit: float) -> None:
    g = Game(lake())
    view = view_after(g, (DOWN, NA), (RIGHT, NA))  # cell 5: all four moves legal
    assert len([a for a in view.legal_actions if not a.is_detect]) == 4
    assert view.believed_slippery >> 1 & 1
    human = StaticHuman(0.0, 0.5, random_moves=random_moves)
    rng = random.Random(11)
    n = 4000
    counts = Counter(human.act(view, rng) for _ in range(n))
    assert set(counts) == set(moves)  # never a detection; the safe mover never goes UP
    expected = n / len(moves)
    chi2 = sum((counts[a] - expected) ** 2 / expected for a in moves)
    assert chi2 < chi2_limit


@pytest.mark.parametrize(("random_moves", "n_random_options"), [("any", 4), ("safe", 3)])
def test_intermediate_expertise_mixes_greedy_and_random(
        random_moves: str, n_random_options: int) -> None:
    g = Game(lake())
    view = view_after(g, (DOWN, NA), (RIGHT, NA))
    human = StaticHuman(0.6, 0.5, random_moves=random_moves)
    rng = random.Random(5)
    n = 4000
    counts = Counter(human.act(view, rng) for _ in range(n))
    # from cell 5 the shortest safe moves are RIGHT (to 6); UP enters the known slippery cell
    share_right = counts[RIGHT] / n
    assert share_right == pytest.approx(0.6 + 0.4 / n_random_options, abs=0.03)
    assert (counts[UP] > 0) is (random_moves == "any")


def test_spontaneous_detection_senses_the_next_unknown_cell() -> None:
    g = Game(lake())
    human = StaticHuman(1.0, 0.5, spontaneous_detect=1.0)
    view = view_after(g)
    assert human.act(view, random.Random(0)) is HumanAction.DETECT_DOWN
    s, _ = g.step(g.initial_state(), int(HumanAction.DETECT_DOWN), int(NA))
    # the detected cell is revealed now, so the human simply moves onto it
    assert human.act(human_view(g, s), random.Random(0)) is DOWN


def test_default_never_detects_on_free_turns() -> None:
    g = Game(pond())
    for seed in range(10):
        states = play(StaticHuman(0.7, 0.5), g, random.Random(seed))
        assert states[-1].detections == 0


def test_spontaneous_detection_respects_the_sensor_limit() -> None:
    g = Game(lake(), RoundParams(sensor_limit=0))
    human = StaticHuman(1.0, 0.5, spontaneous_detect=1.0)
    assert human.act(view_after(g), random.Random(0)) is DOWN


@pytest.mark.parametrize(
    "kwargs",
    [{"psi": 1.5}, {"psi": -0.1}, {"compliance": 1.2}, {"compliance": "0.5"},
     {"detect_share": 2.0}, {"spontaneous_detect": -1.0}, {"explanation_bonus": 3.0},
     {"random_moves": "sometimes"}, {"random_moves": None}],
)
def test_invalid_parameters_are_rejected(kwargs: dict[str, object]) -> None:
    args: dict[str, object] = {"psi": 0.5, "compliance": 0.5, **kwargs}
    with pytest.raises(ValueError):
        StaticHuman(**args)  # type: ignore[arg-type]


def test_acting_after_the_round_is_over_is_an_error() -> None:
    g = Game(lake(), RoundParams(max_steps=1))
    s, _ = g.step(g.initial_state(), int(DOWN), int(NA))
    assert s.done
    with pytest.raises(ValueError, match="round is over"):
        StaticHuman(1.0, 0.5).act(human_view(g, s), random.Random(0))
