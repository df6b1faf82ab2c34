"""Can a participant tell the robots apart by their answer time? (issue 19)

Usage:
  python bench/response_time.py [--moves 30] [--bots 6] [--think-ms 300]
                                [--planner-workers 1] [--database sqlite|postgresql]
                                [--seed 1] [--writes 0]

Starts the real server (``python -m backend serve``) with the shipped evaluation study (every
robot answers 1.0 s after the move; the demo and practice rounds, whose robots hold nothing,
left out), has ``--bots`` bot participants play it at once, each pausing ``--think-ms`` on
average (0.5x to 1.5x) after an answer, and stops once every condition has ``--moves`` moves.
A move's time is measured at the client: from sending ``POST /api/v1/rounds/{id}/actions``
to its reply. One line per condition, then one per pair of conditions:

  condition=<id> n=<moves> min_ms p25_ms median_ms p75_ms max_ms decision_p50_ms
    outside_wait_p50_ms
  pair=<a>~<b> median_diff_ms=<b - a> mann_whitney_p=<two-sided p>

``decision_p50_ms`` is the server's median decision time (worker included), for scale;
``outside_wait_p50_ms`` the median of the client's time less the server's ``response_ms``
(which ends just before the turn is written): the proposal's check, the write of the turn
(whose size differs by robot), the reply and loopback. A large
p-value says the answer times give the robots away no better than chance would; the median
difference is what a participant would have to notice.

``--writes N`` then times N turn writes per condition in this process (the app, a decision
worker, the same database kind; answers held 0.3 s so that the write comes after the hold,
as in the route, but sooner):

  write condition=<id> n=<writes> cpu_median_ms=<writing thread's CPU> wall_median_ms
"""

from __future__ import annotations

import argparse
import random
import re
import shutil
import statistics
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from itertools import combinations
from pathlib import Path
from typing import Any

import yaml
from scipy.stats import mannwhitneyu
from sqlalchemy import create_engine, select

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from backend.bots import RunSettings, run_bots  # noqa: E402
from backend.bots.client import RequestTiming  # noqa: E402
from backend.db.models import Round, Step  # noqa: E402
from backend.humans.population import parse_population  # noqa: E402
from backend.study.definitions.answer_time import search_deadline_s  # noqa: E402
from tests.dbs import database_url  # noqa: E402
from tests.live_server import serve  # noqa: E402

SLUG = "evaluation"
MOVE = re.compile(r"^/api/v1/rounds/(\d+)/actions$")
POPULATION = "static:psi=0.7,theta=beta(60,40)"
WRITE_HOLD_S = 0.3  # --writes: shorter than the study's 1 s so the measurement ends sooner


class Moves:
    """Every answered move's client-side time, by round; a pause after each like a person's."""

    def __init__(self, think_s: float, seed: int) -> None:
        self.think_s = think_s
        self.rng = random.Random(seed)
        self.by_round: dict[int, list[float]] = {}
        self.by_turn: dict[tuple[int, int], float] = {}  # (round, seq): ms
        self.lock = threading.Lock()

    def record(self, timing: RequestTiming) -> None:
        match = MOVE.match(timing.path)
        if timing.method != "POST" or match is None or timing.status != 200:
            return
        with self.lock:
            self.by_round.setdefault(int(match.group(1)), []).append(timing.seconds * 1000)
            seq = (timing.body or {}).get("seq")
            if isinstance(seq, int):
                self.by_turn[int(match.group(1)), seq] = timing.seconds * 1000
            pause = self.think_s * self.rng.uniform(0.5, 1.5)
        time.sleep(pause)

    def per_condition(self, condition_of: dict[int, str]) -> dict[str, list[float]]:
        with self.lock:
            rounds = {r: list(t) for r, t in self.by_round.items()}
        out: dict[str, list[float]] = {}
        for round_id, times in rounds.items():
            if round_id in condition_of:
                out.setdefault(condition_of[round_id], []).extend(times)
        return out


def rounds_of(url: str) -> dict[int, str]:
    engine = create_engine(url)
    try:
        with engine.connect() as db:
            return dict(db.execute(select(Round.id, Round.condition_id)).tuples().all())
    finally:
        engine.dispose()


def server_medians(url: str, by_turn: dict[tuple[int, int], float]
                   ) -> dict[str, tuple[float, float]]:
    """Per condition, the medians of the decision time and of the client's time outside the
    server's measured wait (which ends just before the turn is written): reading the proposal,
    writing the turn, the reply and loopback."""
    engine = create_engine(url)
    try:
        with engine.connect() as db:
            rows = db.execute(select(Round.condition_id, Round.id, Step.seq, Step.decision_ms,
                                     Step.response_ms)
                              .join(Round, Step.round_id == Round.id)).tuples().all()
    finally:
        engine.dispose()
    decided: dict[str, list[float]] = {}
    outside: dict[str, list[float]] = {}
    for condition, round_id, seq, decision_ms, response_ms in rows:
        decided.setdefault(condition, []).append(decision_ms)
        if (round_id, seq) in by_turn and response_ms is not None:
            outside.setdefault(condition, []).append(by_turn[round_id, seq] - response_ms)
    return {c: (statistics.median(v), statistics.median(outside.get(c) or [float("nan")]))
            for c, v in decided.items()}


def study_dir(folder: Path, *, hold_s: float | None = None) -> Path:
    """The evaluation study without its warm-up rounds; ``hold_s`` replaces its answer time
    (and bounds its searches to end the margin before it)."""
    studies = folder / "studies"
    shutil.copytree(ROOT / "study_config", studies)
    path = studies / f"{SLUG}.yaml"
    data = yaml.safe_load(path.read_text())
    data.pop("demo", None)
    data.pop("practice", None)
    data["max_participants"] = None
    if hold_s is not None:
        for condition in data["conditions"]:
            condition["min_decision_time_s"] = hold_s
            if "planner" in condition:
                condition["planner"] = {**condition["planner"],
                                        "max_time_s": search_deadline_s(hold_s)}
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return studies


@contextmanager
def database(kind: str, folder: Path) -> Iterator[str]:
    yield from database_url(kind, folder)


def play(args: argparse.Namespace, folder: Path,
         url: str) -> tuple[dict[str, list[float]], dict[str, tuple[float, float]]]:
    env = {"STUDY_DATABASE_URL": url, "STUDY_CAPACITY_CALIBRATION": "off"}
    with serve(folder, study_dir(folder), planner_workers=args.planner_workers,
               env=env) as server:
        moves = Moves(args.think_ms / 1000, args.seed)
        stop = threading.Event()
        conditions = len(yaml.safe_load((ROOT / "study_config" / f"{SLUG}.yaml")
                                        .read_text())["conditions"])

        def watch() -> None:  # stop the bots once every condition has its moves
            while not stop.wait(1.0):
                counts = moves.per_condition(rounds_of(url))
                if len(counts) == conditions and min(map(len, counts.values())) >= args.moves:
                    stop.set()

        watcher = threading.Thread(target=watch, daemon=True)
        watcher.start()
        settings = RunSettings(url=server.url, study=SLUG, n=args.bots,
                               populations=parse_population(POPULATION), seed=args.seed,
                               concurrency=args.bots, timeout_s=60.0, on_request=moves.record,
                               entry_key=server.entry_key(SLUG))
        run_bots(settings, stop=stop)
        stop.set()
        watcher.join()
        return moves.per_condition(rounds_of(url)), server_medians(url, moves.by_turn)


def write_times(kind: str, folder: Path, writes: int) -> dict[str, list[tuple[float, float]]]:
    """In this process, one request at a time, each answer held ``WRITE_HOLD_S`` as the route
    does: the turn's write (the step, the round, the flush to the database) after the hold,
    as (CPU ms of the writing thread, wall ms) per condition. CPU time is what the write
    itself costs, whatever else the machine is doing."""
    from fastapi.testclient import TestClient

    from backend.api.app import create_app
    from backend.settings import Settings
    from backend.study.participation import flow
    from tests.api.walker import answer_page, greedy_move
    from tests.keys import key_for_app

    times: dict[str, list[tuple[float, float]]] = {}
    real_finish = flow.finish_play

    def finish(session: Any, pending: Any, *args: Any, **kwargs: Any) -> Any:
        wall, cpu = time.perf_counter(), time.thread_time()
        reply = real_finish(session, pending, *args, **kwargs)
        session.flush()  # what the commit would send, inside the timing
        times.setdefault(str(pending.request.settings["id"]), []).append(
            ((time.thread_time() - cpu) * 1000, (time.perf_counter() - wall) * 1000))
        return reply

    with database(kind, folder) as url:
        settings = Settings(database_url=url, planner_workers=1, capacity_calibration="off",
                            study_dir=study_dir(folder, hold_s=WRITE_HOLD_S))
        flow.finish_play = finish
        try:
            with TestClient(create_app(settings)) as client:
                key = key_for_app(client.app, SLUG)
                for n in range(1000):
                    if len(times) == 3 and min(map(len, times.values())) >= writes:
                        break
                    walk_one(client, key, n, answer_page, greedy_move)
        finally:
            flow.finish_play = real_finish
    return times


def walk_one(client: Any, key: str, n: int, answer_page: Any, greedy_move: Any) -> None:
    """One bot participant through the whole study, as the test walker plays it."""
    entry = client.post(f"/api/v1/studies/{SLUG}/participants",
                        json={"recruitment": {"PROLIFIC_PID": f"writes{n:06d}"},
                              "entry_key": key})
    headers = {"Authorization": f"Bearer {entry.json()['token']}"}
    page = entry.json()["page"]
    while page["kind"] != "complete":
        if page["kind"] != "round":
            page = answer_page(client, page, headers)
            continue
        board = page["board"]
        while not board["done"]:
            action, direction = greedy_move(board)
            board = client.post(f"/api/v1/rounds/{board['round_id']}/actions",
                                headers=headers, json={"seq": board["next_seq"],
                                                       "action": action,
                                                       "direction": direction}).json()["board"]
        page = client.post("/api/v1/me/continue", headers=headers).json()


def quartiles(values: list[float]) -> tuple[float, float, float]:
    q1, q2, q3 = statistics.quantiles(values, n=4, method="inclusive")
    return q1, q2, q3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--moves", type=int, default=30, help="moves per condition")
    parser.add_argument("--bots", type=int, default=6)
    parser.add_argument("--think-ms", type=float, default=300.0)
    parser.add_argument("--planner-workers", type=int, default=1)
    parser.add_argument("--database", choices=("sqlite", "postgresql"), default="sqlite")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--writes", type=int, default=0,
                        help="also time this many turn writes per condition in this process "
                             f"(answers held {WRITE_HOLD_S} s; 0: none)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="response-time-") as tmp:
        with database(args.database, Path(tmp)) as url:
            times, servers = play(args, Path(tmp), url)
        (Path(tmp) / "writes").mkdir()
        writes = write_times(args.database, Path(tmp) / "writes", args.writes) \
            if args.writes else {}
    for condition, values in sorted(times.items()):
        q1, q2, q3 = quartiles(values)
        decision, outside = servers.get(condition, (float("nan"), float("nan")))
        print(f"condition={condition} n={len(values)} min_ms={min(values):.1f} "
              f"p25_ms={q1:.1f} median_ms={q2:.1f} p75_ms={q3:.1f} max_ms={max(values):.1f} "
              f"decision_p50_ms={decision:.1f} outside_wait_p50_ms={outside:.2f}")
    for a, b in combinations(sorted(times), 2):
        p = mannwhitneyu(times[a], times[b], alternative="two-sided").pvalue
        diff = statistics.median(times[b]) - statistics.median(times[a])
        print(f"pair={a}~{b} median_diff_ms={diff:.1f} mann_whitney_p={p:.3f}")
    for condition, pairs in sorted(writes.items()):
        cpu, wall = zip(*pairs, strict=True)
        print(f"write condition={condition} n={len(pairs)} "
              f"cpu_median_ms={statistics.median(cpu):.2f} "
              f"wall_median_ms={statistics.median(wall):.2f}")


if __name__ == "__main__":
    main()
