"""Benchmark of the domain's hot paths on the paper's maps: world transitions and path queries.

Usage: python bench/domain.py [--seconds S]
Prints one line per measurement: what was measured, operations per second.
"""

from __future__ import annotations

import argparse
import random
import time

from backend.domain import DistanceOracle, Game, RobotAction
from backend.map_library import load_maps

PAPER_MAPS = [f"MAP{i}" for i in range(14)]


def bench_transitions(games: list[Game], seconds: float) -> tuple[int, float]:
    """Random legal play with random robot answers, restarting rounds as they end."""
    rng = random.Random(1)
    robot_actions = list(RobotAction)
    count = 0
    started = time.perf_counter()
    deadline = started + seconds
    while time.perf_counter() < deadline:
        for game in games:
            state = game.initial_state()
            while not state.done:
                legal = game.legal_human_actions(state)
                human = legal[rng.randrange(len(legal))]
                state, _ = game.step(state, human, robot_actions[rng.randrange(5)])
                count += 1
    return count, time.perf_counter() - started


def bench_paths(games: list[Game], seconds: float, *, cold: bool) -> tuple[int, float]:
    """Goal distance + best direction queries under random knowledge states."""
    rng = random.Random(2)
    count = 0
    started = time.perf_counter()
    deadline = started + seconds
    while time.perf_counter() < deadline:
        for game in games:
            oracle = DistanceOracle(game.layout) if cold else game.oracle
            lay = game.layout
            for _ in range(200):
                # knowledge varies over a few believed-slippery cells, as within one round
                blocked = lay.holes | (game.grid.slippery & rng.getrandbits(lay.size))
                if cold:
                    blocked |= rng.getrandbits(lay.size) & rng.getrandbits(lay.size)
                cell = rng.randrange(lay.size)
                oracle.distances(blocked)
                oracle.next_direction(cell, blocked)
                count += 1
    return count, time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seconds", type=float, default=2.0, help="time per measurement")
    args = parser.parse_args()
    maps = load_maps()
    games = [Game(maps[name]) for name in PAPER_MAPS]
    for label, (n, dt) in (
        ("world transitions (Game.step, random legal play)", bench_transitions(games,
                                                                               args.seconds)),
        ("path queries, warm cache (distance map + best move)",
         bench_paths(games, args.seconds, cold=False)),
        ("path queries, cold (new knowledge state each query: BFS)",
         bench_paths(games, args.seconds, cold=True)),
    ):
        print(f"{label}: {n / dt:,.0f} per second ({n} in {dt:.2f} s)")


if __name__ == "__main__":
    main()
