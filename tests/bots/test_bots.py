"""The piloting bots: against the real server (``tests/live_server.py``, fresh SQLite), their
command line's failure modes, and the pieces that must be exact without a server (the view a
model gets, seeded answers and rankings)."""

from __future__ import annotations

import ast
import contextlib
import io
import itertools
import json
import random
import sqlite3
import statistics
from collections import defaultdict
from dataclasses import fields
from datetime import datetime
from pathlib import Path
from typing import Any

import pytest
import yaml

from backend.bots.__main__ import main
from backend.bots.answers import random_answers, random_ranking
from backend.bots.conditions import longest_repeat
from backend.bots.player import RoundPlayer, layout_of
from backend.bots.records import TurnRecord
from backend.db.models import Round
from backend.domain.rules import Game, RoundParams
from backend.domain.turns import resolve_turn
from backend.domain.views import human_view
from backend.humans.population import parse_human, parse_population
from backend.map_library import load_maps
from backend.study.decisions.engine import grid_for
from backend.study.definitions.instruments import (
    load_instruments,
    ranking_keys,
    validate_answers,
    validate_ranking,
)
from backend.study.participation import game as server_game
from tests.live_server import ROOT, copy_study_config, free_port, serve

POPULATIONS = "static:psi=0.7,theta=beta(60,40); dynamic:rule=outcome,psi=0.9"
SEED = 11


def _run_main(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


# --- against the real server ------------------------------------------------------------
@pytest.fixture(scope="module")
def bot_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[int, dict[str, Any], Path]:
    folder = tmp_path_factory.mktemp("bots")
    studies = copy_study_config(folder / "studies")
    with serve(folder, studies) as server:
        code, out, err = _run_main(["--study", "demo", "--n", "3", "--population", POPULATIONS,
                                    "--url", server.url, "--seed", str(SEED), "--json",
                                    "--key", server.entry_key("demo")])
        assert code == 0, f"{out}\n{err}\n{server.log_text()[-3000:]}"
        assert "bots 3/3 done" in err  # the progress line went to stderr
        return code, json.loads(out), server.database


def _rows(database: Path, sql: str, *args: Any) -> list[sqlite3.Row]:
    with contextlib.closing(sqlite3.connect(f"file:{database}?mode=ro", uri=True)) as db:
        db.row_factory = sqlite3.Row
        return db.execute(sql, args).fetchall()


def test_bots_complete_the_demo_study_as_flagged_participants(
        bot_run: tuple[int, dict[str, Any], Path]) -> None:
    _, summary, database = bot_run
    assert (summary["completed"], summary["failed"], summary["errors"]) == (3, 0, [])
    people = _rows(database, "SELECT * FROM participants ORDER BY external_id")
    assert [p["external_id"] for p in people] == [f"bot-{SEED}-{i}" for i in range(3)]
    assert all(p["status"] == "completed" and p["is_bot"] == 1 and p["study_slug"] == "demo"
               for p in people)
    for person in people:
        plan = json.loads(person["plan"])
        rounds = _rows(database, "SELECT * FROM rounds WHERE participant_id = ? ORDER BY "
                       '"index"', person["id"])
        planned = [p for p in plan if p["kind"] == "round"]
        assert [r["index"] for r in rounds] == [p["round_index"] for p in planned]
        assert all(r["status"] == "finished" for r in rounds)
        for round_ in rounds:  # every round really ended: at the goal or out of steps
            assert round_["reached_goal"] == 1 or round_["steps_used"] == 50
        for page in (p for p in plan if p["kind"] == "questionnaire"):
            answered = _rows(database, "SELECT item_id FROM questionnaire_responses WHERE "
                             "participant_id = ? AND instrument = ? AND context = ?",
                             person["id"], page["instrument"], page["context"])
            assert answered, f"no answers to {page['instrument']} ({page['context']})"
        ranks = _rows(database, "SELECT numeric FROM questionnaire_responses WHERE "
                      "participant_id = ? AND instrument = 'ranking'", person["id"])
        ranking_page = next(p for p in plan if p["kind"] == "ranking")
        assert sorted(r["numeric"] for r in ranks) == [
            float(i) for i in range(1, len(ranking_page["conditions"]) + 1)]


def test_the_summary_matches_the_database(bot_run: tuple[int, dict[str, Any], Path]) -> None:
    _, summary, database = bot_run
    rounds = _rows(database, "SELECT * FROM rounds")
    assert summary["rounds"] == {"finished": len(rounds),
                                 "main": sum(r["kind"] == "main" for r in rounds)}
    steps = _rows(database, "SELECT COUNT(*) AS n FROM steps")[0]["n"]
    assert summary["moves"]["total"] == steps
    config = yaml.safe_load((ROOT / "study_config" / "demo.yaml").read_text())
    labels = {c["id"]: c["label"] for c in config["conditions"]}
    by_condition: dict[str, list[float]] = {}
    for r in rounds:
        if r["kind"] == "main":
            by_condition.setdefault(r["condition_id"], []).append(r["score"])
    assert {labels[c] for c in by_condition} == set(summary["reward_by_condition"])
    for condition, scores in by_condition.items():
        row = summary["reward_by_condition"][labels[condition]]
        assert row["condition_id"] == condition
        assert row["n"] == len(scores)
        assert row["mean"] == pytest.approx(statistics.fmean(scores))
        expected_sd = statistics.stdev(scores) if len(scores) > 1 else None
        assert row["sd"] == (pytest.approx(expected_sd) if expected_sd is not None else None)
    specs = [factory.label for factory in parse_population(POPULATIONS)]
    groups = summary["populations"]
    assert list(groups) == specs  # bots 0 and 2 play the first spec, bot 1 the second
    assert [groups[s]["participants"] for s in specs] == [2, 1]
    assert sum(g["moves"] for g in groups.values()) == steps
    assert summary["completion_s"]["max"] >= summary["completion_s"]["median"] > 0
    _check_conditions(summary["conditions"], rounds, database)


def _check_conditions(rows: list[dict[str, Any]], rounds: list[sqlite3.Row],
                      database: Path) -> None:
    """The per-condition figures the bots computed from their replies equal the database's."""
    turns: dict[int, list[TurnRecord]] = defaultdict(list)
    for step in _rows(database, 'SELECT * FROM steps ORDER BY round_id, "index"'):
        turns[step["round_id"]].append(TurnRecord(
            human_action=step["human_action"], robot_action=step["robot_action"],
            pos_before=step["pos_before"], intervened=step["robot_action"] != "no_assist",
            fell=bool(step["fell"]), reached_goal=False))
    groups: dict[tuple[str, str], list[sqlite3.Row]] = defaultdict(list)
    for r in rounds:
        groups[(r["kind"], r["condition_id"])].append(r)
    # demo.yaml's demo and practice ids are the slugs of their labels, which the bots use
    assert {(row["kind"], row["condition"]) for row in rows} == set(groups)
    assert [row["kind"] for row in rows] == sorted(
        (row["kind"] for row in rows), key=("main", "practice", "demo").index)
    for row in rows:
        group = groups[(row["kind"], row["condition"])]
        group_turns = [t for r in group for t in turns[r["id"]]]
        assert row["rounds"] == len(group) and row["turns"] == len(group_turns)
        assert row["goal_rate"] == pytest.approx(
            sum(r["reached_goal"] for r in group) / len(group))
        assert row["interventions_per_turn"] == pytest.approx(
            sum(t.intervened for t in group_turns) / len(group_turns))
        assert row["interventions"] == sum(r["interventions"] for r in group)
        assert row["falls_per_round"] == pytest.approx(sum(r["falls"] for r in group)
                                                       / len(group))
        assert row["mean_team_reward"] == pytest.approx(statistics.fmean(
            r["score"] for r in group))
        assert row["max_repeat_interventions"] == max(longest_repeat(turns[r["id"]])
                                                      for r in group)
        assert row["fallbacks"] is None  # the participant API does not say, so neither do bots
    by_name = {(row["kind"], row["condition"]): row for row in rows}
    assert by_name[("practice", "practice_robot")]["interventions"] == 0  # no_assist
    # interrupting robots can never repeat: no intervention takes effect right after one
    for key in (("main", "interrupt_explain"), ("demo", "demo_robot")):
        assert by_name[key]["max_repeat_interventions"] <= 1


def test_arrivals_can_be_spread_out_as_real_participants_trickle_in(tmp_path: Path) -> None:
    studies = copy_study_config(tmp_path / "studies")
    with serve(tmp_path, studies) as server:
        code, out, err = _run_main(["--study", "demo", "--n", "3", "--url", server.url,
                                    "--seed", "3", "--concurrency", "3",
                                    "--arrive-over", "3", "--json",
                                    "--key", server.entry_key("demo")])
        assert code == 0, f"{out}\n{err}\n{server.log_text()[-3000:]}"
        created = [datetime.fromisoformat(r["created_at"]) for r in _rows(
            server.database, "SELECT created_at FROM participants ORDER BY created_at")]
    gaps = [(b - a).total_seconds() for a, b in itertools.pairwise(created)]
    assert len(gaps) == 2
    assert all(0.7 <= gap <= 2.5 for gap in gaps), gaps  # one second apart, not at once


# --- the command line's failures ------------------------------------------------------------
def test_without_a_bot_key_the_bots_do_not_start(monkeypatch: pytest.MonkeyPatch) -> None:
    # without a key the server would count them as real participants
    monkeypatch.delenv("STUDY_BOT_KEY", raising=False)
    code, out, err = _run_main(["--n", "1", "--url", "http://127.0.0.1:9"])
    assert code == 2 and out == ""
    assert "python -m backend entry-key --study demo --kind bot" in err


def test_a_bad_population_spec_exits_2_with_the_parsers_message() -> None:
    spec = "static:psi=2,theta=beta(60,40)"
    with pytest.raises(ValueError) as parsed:
        parse_population(spec)
    code, out, err = _run_main(["--population", spec, "--url", "http://127.0.0.1:9"])
    assert code == 2
    assert str(parsed.value) in err and out == ""


def test_an_unreachable_server_fails_cleanly() -> None:
    url = f"http://127.0.0.1:{free_port()}"  # nothing listens there
    code, out, err = _run_main(["--n", "2", "--url", url, "--json", "--quiet", "--key", "k"])
    assert code == 1
    summary = json.loads(out)
    assert (summary["completed"], summary["failed"]) == (0, 2)
    assert [(e["kind"], e["count"]) for e in summary["errors"]] == [("network ConnectError", 2)]
    assert "/participants" in summary["errors"][0]["messages"][0]
    assert "Traceback" not in err
    text_code, text, _ = _run_main(["--n", "1", "--url", url, "--quiet", "--key", "k"])
    assert text_code == 1 and "network ConnectError: 1" in text


def test_help_shows_examples() -> None:
    code, out, _ = _run_main(["--help"])
    assert code == 0 and "python -m backend.bots --study demo --n 20" in out


# --- without a server -----------------------------------------------------------------------
FORBIDDEN = ("backend.api", "backend.db", "backend.study", "sqlalchemy", "sqlite3")


def _forbidden_imports(source: str) -> list[str]:
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found += [a.name for a in node.names if a.name.startswith(FORBIDDEN)]
        elif isinstance(node, ast.ImportFrom) and node.module:
            found += [node.module] if node.module.startswith(FORBIDDEN) else []
    return found


def test_bots_use_only_the_http_api() -> None:
    """A bot is a participant: it may not reach into the server's database or services."""
    assert _forbidden_imports("import sqlite3\nfrom backend.db import repo\nimport random") == [
        "sqlite3", "backend.db"]
    found = {p.name: uses for p in (ROOT / "backend" / "bots").glob("*.py")
             if (uses := _forbidden_imports(p.read_text()))}
    assert found == {}


def test_the_rebuilt_view_is_the_participants_view_turn_after_turn() -> None:
    """Play rounds with random proposals and robot answers (falls, detections, interruptions,
    take-controls), show each state as the server's board, and check the view the bot rebuilds
    from boards and replies equals the human's true view, apart from the map's name and the
    reward weights the board does not carry."""
    rules = {"max_steps": 50, "alpha": 10, "rho": 2, "kappa": 30, "sensor_limit": 3}
    grid = load_maps()["SMALL1"]
    game = Game(grid, RoundParams(**rules))
    rng = random.Random(5)
    falls = detections = interventions = 0
    for episode in range(12):
        state = game.initial_state()
        round_ = Round(id=episode + 1, kind="main", status="playing", last_seq=0,
                       map_name="SMALL1", rules=rules, world=list(state))
        player = RoundPlayer(parse_human("static:psi=0.5,theta=0.5"),
                             server_game.board(round_), random.Random(episode))
        while not state.done:
            board = server_game.board(round_)
            rebuilt, truth = player.view(board), human_view(game, state)
            assert layout_of(board) == rebuilt.layout
            assert rebuilt.layout.holes == truth.layout.holes and rebuilt.pos == truth.pos
            for name in (f.name for f in fields(truth) if f.name not in ("layout", "params")):
                assert getattr(rebuilt, name) == getattr(truth, name), name
            assert rebuilt.params.max_steps == truth.params.max_steps
            assert rebuilt.params.sensor_limit == truth.params.sensor_limit
            human = rng.choice(truth.legal_actions)
            outcome = resolve_turn(game, state, int(human), rng.randrange(5))
            falls += outcome.fell
            detections += human.is_detect
            interventions += outcome.effective_robot_action.intervenes
            player.observe(server_game.turn_view(outcome))
            state = outcome.after
            round_.world = list(state)
    assert falls and detections and interventions  # every case the tracking handles was seen


def test_a_model_built_from_the_board_only_proposes_legal_actions() -> None:
    rules = {"max_steps": 50, "alpha": 10, "rho": 2, "kappa": 30, "sensor_limit": 3}
    for spec in ("static:psi=0.7,theta=beta(60,40),oracle=true", "dynamic:rule=take_control"):
        round_ = Round(id=1, kind="main", status="playing", last_seq=0, map_name="SMALL3",
                       rules=rules, world=server_game.initial_world(grid_for("SMALL3"), rules))
        board = server_game.board(round_)
        player = RoundPlayer(parse_human(spec), board, random.Random(1))
        for _ in range(20):
            action = player.choose(board)
            assert server_game.action_name(action) in board["legal_actions"]


INSTRUMENTS = load_instruments(ROOT / "study_config" / "instruments")


@pytest.mark.parametrize("instrument_id", sorted(INSTRUMENTS))
def test_random_answers_are_valid_and_seeded(instrument_id: str) -> None:
    instrument = INSTRUMENTS[instrument_id]
    as_page = instrument.model_dump(mode="json")  # what the questionnaire page carries
    draws = [random_answers(as_page, random.Random(f"seed-{s}")) for s in range(20)]
    for answers in draws:
        validate_answers(instrument, answers)  # raises AnswersInvalid on any bad item
    again = [random_answers(as_page, random.Random(f"seed-{s}")) for s in range(20)]
    assert again == draws
    assert len({json.dumps(a, sort_keys=True) for a in draws}) > 1  # not one fixed answer


def test_random_rankings_are_complete_permutations_of_the_keys_and_seeded() -> None:
    keys = ranking_keys("bot-public-id", [f"c{i}" for i in range(4)])
    robots = [{"key": key, "label": f"Robot {i}"} for i, key in enumerate(keys)]
    rankings = [random_ranking(robots, random.Random(s)) for s in range(30)]
    for ranking in rankings:
        assert validate_ranking(ranking, keys) == [keys[key] for key in ranking]
    assert rankings == [random_ranking(robots, random.Random(s)) for s in range(30)]
    assert len({tuple(r) for r in rankings}) > 5
