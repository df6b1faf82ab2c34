"""Equal decision time (issue 19): a participant cannot tell the robots apart by how long they
take to answer. On the real server, three robots share one answer time (a heuristic, a
Bayes-POMCP and an adversarial Bayes-POMCP whose searches would run past it if nothing bounded
them); moves are timed at the client, one request in flight at a time, the conditions
interleaved so that any slowdown of the machine touches them all alike."""

from __future__ import annotations

import random
import statistics
import time
from itertools import combinations
from pathlib import Path
from typing import Any

import httpx
import yaml
from sqlalchemy import create_engine, select

from backend.db.models import Round, Step
from backend.study.definitions.answer_time import search_deadline_s
from tests.live_server import copy_study_config, serve

HOLD_S = 0.3
# far more simulations than fit before the answer time, and no max_time_s: only the runtime
# bound (the answer time less the safety margin) can end these searches in time
SEARCH = {"n_sims": 1_000_000}
MOVES_PER_ROUND = 6  # max_steps: every turn here costs one step, so a round is 6 answers
PARTICIPANTS = 3  # each plays all three robots (one round each): 18 answers per robot
# medians of answers held to one deadline differ by a few milliseconds; a search that ran
# past it would add at least the difference between its own bound and the hold
MEDIAN_TOLERANCE_S = 0.025


def timing_study() -> dict[str, Any]:
    hold = {"min_decision_time_s": HOLD_S}
    return {
        "slug": "timing", "title": "Answer times", "description": "equal decision time",
        "estimated_minutes": 5, "allow_repeat_participation": True,
        "completion": {"code": "TIMING"}, "consent": {"text": "A test study."},
        "rules": {"max_steps": MOVES_PER_ROUND},
        "conditions": [
            {"id": "heuristic", "label": "Robot A", "policy": "heuristic",
             "style": "interrupt_explain", **hold},
            {"id": "bayes", "label": "Robot B", "policy": "bayes_pomcp", "planner": SEARCH,
             **hold},
            {"id": "adversarial", "label": "Robot C", "policy": "adv_bayes_pomcp",
             "planner": SEARCH, **hold},
        ],
        "rounds_per_condition": 1, "counterbalance": "latin_square",
        # 8x8 maps whose goal is 16 or more steps away: no round ends before its last step
        "maps": {"pool": ["MAP4", "MAP10", "MAP12"]},
        "debrief": {"title": "About the robots", "text": "Robot C was built to mislead."},
    }


class Player:
    """One participant over HTTP: pages answered as they come, random legal moves."""

    def __init__(self, url: str, key: str, index: int) -> None:
        self.http = httpx.Client(base_url=url, timeout=30)
        self.rng = random.Random(index)
        reply = self.http.post("/api/v1/studies/timing/participants",
                               json={"recruitment": {}, "entry_key": key})
        assert reply.is_success, reply.text
        self.http.headers["Authorization"] = f"Bearer {reply.json()['token']}"
        self.page: dict[str, Any] = reply.json()["page"]
        self.board: dict[str, Any] | None = None
        self.done = False

    def step(self, times: dict[int, list[float]]) -> None:
        """One request: a move in a round (timed, keyed by round id), else a page answer."""
        if self.board is not None and not self.board["done"]:
            self._move(times)
            return
        kind = self.page["kind"]
        if kind == "complete":
            self.done = True
        elif kind == "consent":
            self._post("/api/v1/me/consent", {"agree": True})
        elif kind == "round" and self.board is None:
            self.board = self.page["board"]
        elif kind == "round":  # finished: on to the next page
            self.board = None
            self._post("/api/v1/me/continue", None)
        else:  # instructions, transitions, the debriefing
            self._post("/api/v1/me/continue", None)

    def _post(self, path: str, body: dict[str, Any] | None) -> None:
        reply = self.http.post(path, json=body)
        assert reply.status_code == 200, reply.text
        self.page = reply.json()

    def _move(self, times: dict[int, list[float]]) -> None:
        board = self.board
        assert board is not None
        moves = [a for a in board["legal_actions"] if a.startswith("move_")]
        verb, _, direction = self.rng.choice(moves).partition("_")
        sent = time.perf_counter()
        reply = self.http.post(f"/api/v1/rounds/{board['round_id']}/actions",
                               json={"seq": board["next_seq"], "action": verb,
                                     "direction": direction})
        seconds = time.perf_counter() - sent
        assert reply.status_code == 200, reply.text
        times.setdefault(board["round_id"], []).append(seconds)
        self.board = reply.json()["board"]


def play(url: str, key: str) -> dict[int, list[float]]:
    """Every participant to the end, one request at a time in turn: the conditions' moves
    interleave in time."""
    players = [Player(url, key, n) for n in range(PARTICIPANTS)]
    times: dict[int, list[float]] = {}
    for _ in range(1000):
        waiting = [p for p in players if not p.done]
        if not waiting:
            return times
        for player in waiting:
            player.step(times)
    raise AssertionError("the participants did not finish")


def test_every_robot_answers_at_the_common_deadline(tmp_path: Path) -> None:
    studies = copy_study_config(tmp_path / "studies")
    (studies / "timing.yaml").write_text(yaml.safe_dump(timing_study(), sort_keys=False))
    with serve(tmp_path, studies, planner_workers=1) as server:
        by_round = play(server.url, server.entry_key("timing"))
    engine = create_engine(server.database_url)
    with engine.connect() as db:
        condition_of = dict(db.execute(select(Round.id, Round.condition_id)).tuples().all())
        decisions = db.execute(select(Step.decision_info, Step.fallback)).tuples().all()
    engine.dispose()
    times: dict[str, list[float]] = {}
    for round_id, seconds in by_round.items():
        times.setdefault(condition_of[round_id], []).extend(seconds)
    assert {c: len(t) for c, t in times.items()} == {
        c: PARTICIPANTS * MOVES_PER_ROUND for c in ("heuristic", "bayes", "adversarial")}
    summary = {c: (min(t), statistics.median(t), max(t)) for c, t in times.items()}
    for condition, (fastest, _, _) in summary.items():
        assert fastest >= HOLD_S, f"{condition} answered before the hold: {summary}"
    for a, b in combinations(sorted(summary), 2):
        (low_a, median_a, high_a), (low_b, median_b, high_b) = summary[a], summary[b]
        assert max(low_a, low_b) <= min(high_a, high_b), f"{a} and {b} never overlap: {summary}"
        assert abs(median_a - median_b) < MEDIAN_TOLERANCE_S, f"{a} vs {b}: {summary}"
    # the searches were cut by the runtime bound (one simulation may end past it), not by
    # n_sims or the worker deadline's fallback
    searches = [info for info, _ in decisions if info.get("searched")]
    assert searches and all(info["n_sims"] < SEARCH["n_sims"] for info in searches)
    bound = search_deadline_s(HOLD_S)
    late = [info["elapsed_s"] for info in searches if info["elapsed_s"] > bound + 0.05]
    assert late == [], f"searches past the {bound:g} s bound: {late}"
    assert [fallback for _, fallback in decisions if fallback is not None] == []
