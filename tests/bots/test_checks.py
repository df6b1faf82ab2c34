"""The bots and the pages between the rounds: a comprehension check they are not told the
answers to (they keep the right answers and try new options for the wrong ones), transition
and debriefing pages, a ranking that starts in the participant's own order, and a
participation the server ends early, which must stop the bot with a clear failure."""

from __future__ import annotations

import contextlib
import io
import json
import random
import shutil
import sqlite3
from pathlib import Path
from typing import Any

import httpx
import pytest

from backend.bots.__main__ import main
from backend.bots.answers import comprehension_answers
from backend.bots.client import BotParticipant
from backend.humans.population import parse_human
from tests.live_server import ROOT, serve

STUDY = """
slug: {slug}
title: "Bot checks"
description: "A comprehension check, transitions and a debriefing."
estimated_minutes: 4
completion: {{code: "BOTS1", redirect_url: null}}
consent: {{text: "A test study."}}
rules: {{max_steps: 50, sensor_limit: 3}}
conditions:
  - {{id: alpha, label: "Robot A", colour: "#d55e00", policy: heuristic, style: interrupt_explain}}
  - {{id: beta, label: "Robot B", policy: no_assist}}
rounds_per_condition: 1
counterbalance: latin_square
maps: {{pool: [SMALL3, SMALL4], assignment: fixed}}
questionnaires: {{post_round: [trust], post_study_ranking: true}}
comprehension: {{instrument: {check}, max_attempts: {tries}, on_fail: failed_checks}}
transitions:
  before_main: {{title: "The real rounds", text: "They count."}}
  new_robot: {{title: "A new robot", text: "You will now work with {{robot}}."}}
debrief: {{title: "About this study", text: "Thank you."}}
"""


def _check(check_id: str, questions: int, options: int) -> str:
    lines = [f"id: {check_id}", 'title: "Check"', "items:"]
    for q in range(questions):
        lines += [f"  - id: q{q}", "    type: single_choice", f'    text: "Question {q}?"',
                  "    options:"]
        lines += [f'      - {{value: o{o}, label: "Option {o}"}}' for o in range(options)]
        lines += [f"    correct: o{(q * 7 + 1) % options}", "    instructions: ice"]
    return "\n".join(lines) + "\n"


def _run(argv: list[str]) -> tuple[int, dict[str, Any], str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, json.loads(out.getvalue()), err.getvalue()


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Any:
    folder = tmp_path_factory.mktemp("bot-checks")
    studies = folder / "studies"
    (studies / "instruments").mkdir(parents=True)
    shutil.copy(ROOT / "study_config" / "instruments" / "trust.yaml", studies / "instruments")
    # three options and three tries: a bot that never repeats a wrong option always passes
    (studies / "instruments" / "easy_check.yaml").write_text(_check("easy_check", 2, 3))
    (studies / "checks.yaml").write_text(STUDY.format(slug="checks", check="easy_check",
                                                      tries=3))
    # one try at six four-option questions: the bots (seeded) fail it
    (studies / "instruments" / "hard_check.yaml").write_text(_check("hard_check", 6, 4))
    (studies / "strict.yaml").write_text(STUDY.format(slug="strict", check="hard_check",
                                                      tries=1))
    with serve(folder, studies) as live:
        yield live


def _rows(database: Path, sql: str) -> list[sqlite3.Row]:
    with contextlib.closing(sqlite3.connect(f"file:{database}?mode=ro", uri=True)) as db:
        db.row_factory = sqlite3.Row
        return db.execute(sql).fetchall()


def test_bots_pass_the_check_by_keeping_right_answers_and_walk_every_page(server: Any) -> None:
    code, summary, err = _run(["--study", "checks", "--n", "4", "--url", server.url,
                               "--seed", "5", "--json", "--quiet",
                               "--key", server.entry_key("checks")])
    assert code == 0, f"{summary}\n{err}\n{server.log_text()[-3000:]}"
    assert (summary["completed"], summary["failed"], summary["errors"]) == (4, 0, [])
    people = _rows(server.database, "SELECT id, status, checks FROM participants")
    assert len(people) == 4 and all(p["status"] == "completed" for p in people)
    tries = [json.loads(p["checks"])["comprehension"] for p in people]
    assert all(t["passed"] and t["attempts"] <= 3 for t in tries)
    assert any(t["attempts"] > 1 for t in tries)  # some bots needed a second try
    for person in people:  # a right answer is kept; a wrong one is never given again
        answers: dict[str, dict[str, tuple[str, float]]] = {}
        for row in _rows(server.database, "SELECT context, item_id, value, scored FROM "
                         f"questionnaire_responses WHERE participant_id = {person['id']} "
                         "AND instrument = 'easy_check'"):
            answers.setdefault(row["item_id"], {})[row["context"]] = (row["value"],
                                                                      row["scored"])
        for given in answers.values():
            tries = [given[f"attempt_{n}"] for n in range(1, len(given) + 1)]
            right = next(i for i, (_, scored) in enumerate(tries) if scored == 1.0)
            assert {value for value, _ in tries[right:]} == {tries[right][0]}
            assert len({value for value, _ in tries[:right + 1]}) == right + 1
    visits = _rows(server.database, "SELECT DISTINCT kind FROM page_visits")
    assert {"comprehension", "transition", "debrief", "ranking"} <= {v["kind"] for v in visits}


def test_a_bot_whose_participation_ends_stops_with_the_reason(server: Any) -> None:
    code, summary, _ = _run(["--study", "strict", "--n", "2", "--url", server.url,
                             "--seed", "5", "--json", "--quiet",
                             "--key", server.entry_key("strict")])
    assert code == 1
    assert (summary["completed"], summary["failed"]) == (0, 2)
    assert [(e["kind"], e["count"]) for e in summary["errors"]] == [("bot ended failed_checks",
                                                                     2)]
    people = _rows(server.database, "SELECT status FROM participants WHERE study_slug = "
                   "'strict'")
    assert [p["status"] for p in people] == ["failed_checks"] * 2


# --- without a server -----------------------------------------------------------------------
def _fake_server(monkeypatch: pytest.MonkeyPatch, pages: dict[str, Any],
                 seen: list[tuple[str, Any]]) -> None:
    """The bots' HTTP client answers from ``pages``: a path -> (status, body) or a function of
    the request's JSON body."""
    def handle(request: httpx.Request) -> httpx.Response:
        body = json.loads(request.content) if request.content else None
        seen.append((request.url.path, body))
        answer = pages[request.url.path]
        status, reply = answer(body) if callable(answer) else answer
        return httpx.Response(status, json=reply)

    real = httpx.Client

    def client(**kwargs: Any) -> httpx.Client:
        return real(transport=httpx.MockTransport(handle), **kwargs)

    monkeypatch.setattr("backend.bots.client.httpx.Client", client)


def _bot() -> BotParticipant:
    return BotParticipant("http://bots.test", "s", parse_human("static:psi=0.5,theta=0.5"),
                          index=0, seed=1, sleep=lambda _: None)


ENTRY = "/api/v1/studies/s/participants"


def _entry(page: dict[str, Any]) -> tuple[int, dict[str, Any]]:
    return 201, {"token": "t", "participant_code": "P1", "page": page}


@pytest.mark.parametrize("status", ["failed_checks", "screened_out"])
def test_an_ended_page_stops_the_bot(monkeypatch: pytest.MonkeyPatch, status: str) -> None:
    seen: list[tuple[str, Any]] = []
    _fake_server(monkeypatch, {ENTRY: _entry({"kind": "comprehension", "status": status})},
                 seen)
    result = _bot().run()
    assert result.failure is not None and result.failure.kind == f"bot ended {status}"
    assert [path for path, _ in seen] == [ENTRY]  # nothing more was tried


def test_a_refusal_because_the_participation_ended_stops_the_bot(
        monkeypatch: pytest.MonkeyPatch) -> None:
    seen: list[tuple[str, Any]] = []
    ended = (409, {"error": "participation_ended", "message": "this participation has ended",
                   "detail": {"status": "timed_out"}})
    _fake_server(monkeypatch, {ENTRY: _entry({"kind": "transition", "status": "playing"}),
                               "/api/v1/me/continue": ended}, seen)
    result = _bot().run()
    assert result.failure is not None and result.failure.kind == "bot ended timed_out"
    assert len(seen) == 2


def test_an_untouched_ranking_is_sent_confirmed(monkeypatch: pytest.MonkeyPatch) -> None:
    seen: list[tuple[str, Any]] = []
    start = [{"key": "only", "label": "Robot A", "colour": None}]

    def rank(body: dict[str, Any]) -> tuple[int, dict[str, Any]]:
        if body["ranking"] == ["only"] and body.get("confirm_unchanged") is not True:
            return 409, {"error": "ranking_unchanged", "message": "confirm it"}
        return 200, {"kind": "debrief", "status": "post_study"}

    _fake_server(monkeypatch, {
        ENTRY: _entry({"kind": "ranking", "status": "post_study", "conditions": start}),
        "/api/v1/me/ranking": rank,
        "/api/v1/me/continue": (200, {"kind": "complete", "status": "completed",
                                      "completion_code": "C1"})}, seen)
    result = _bot().run()
    assert result.failure is None and result.completed and result.completion_code == "C1"
    assert seen[1] == ("/api/v1/me/ranking", {"ranking": ["only"], "confirm_unchanged": True})
    assert seen[2][0] == "/api/v1/me/continue"  # the debriefing page


def test_comprehension_tries_keep_right_answers_and_never_repeat_a_wrong_one() -> None:
    options = 4
    instrument = {"items": [{"id": f"q{q}", "type": "single_choice",
                             "options": [{"value": f"o{o}", "label": f"O{o}"}
                                         for o in range(options)]} for q in range(5)]}
    for seed in range(30):
        rng = random.Random(seed)
        correct = {f"q{q}": f"o{rng.randrange(options)}" for q in range(5)}
        tried: dict[str, set[str]] = {}
        previous: dict[str, Any] = {}
        wrong: set[str] = set()
        history = []
        for _ in range(options):
            answers = comprehension_answers(instrument, previous, wrong, tried, rng)
            assert set(answers) == set(correct)
            history.append(answers)
            wrong = {q for q, a in answers.items() if a != correct[q]}
            previous = answers
            if not wrong:
                break
        assert not wrong, f"seed {seed}: not right after {options} tries"
        for q in correct:
            given = [h[q] for h in history]
            first_right = given.index(correct[q])
            assert all(g == correct[q] for g in given[first_right:])  # kept once right
            assert len(set(given[:first_right + 1])) == first_right + 1  # no wrong one twice
    again = comprehension_answers(instrument, {}, set(), {}, random.Random(3))
    assert again == comprehension_answers(instrument, {}, set(), {}, random.Random(3))
