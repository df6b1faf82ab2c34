"""The study data export, on SQLite and PostgreSQL: participants walked over the HTTP API,
then exported and read back (csv module and pandas) against the database and the codebook."""

from __future__ import annotations

import csv
import io
import math
import re
import shutil
import zipfile
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

import pandas as pd
import pytest
from fastapi.testclient import TestClient
from sqlalchemy import select, update
from sqlalchemy.orm import Session, sessionmaker

from backend.api.app import create_app
from backend.db.models import Event, Participant, QuestionnaireResponse, Round, Step
from backend.export import build_parser, main
from backend.settings import Settings
from backend.study.data.codebook import FILES
from backend.study.data.export import (
    FILE_NAMES,
    TABLES,
    iter_rows,
    stream_zip,
    write_directory,
)
from backend.study.errors import Conflict, InvalidRequest, NotFound
from tests.api.walker import answer_page, play_round, valid_answers, walk
from tests.dbs import BACKENDS, database_url

HYPERLINK = '=HYPERLINK("x")'
DEMOGRAPHICS = {"age": 34, "gender": "self_describe", "gender_self_description": HYPERLINK}
NARS = {"nars_01": 2, "nars_02": 4, "nars_03": 1, "nars_04": 5, "nars_05": 1, "nars_06": 4,
        "nars_07": 3, "nars_08": 2, "nars_09": 5, "nars_10": 1, "nars_11": 3, "nars_12": 2,
        "nars_13": 4, "nars_14": 3}
# by hand: nars_01, nars_05 and nars_06 are reverse-keyed (6 - answer): 4, 5, 2
NARS_MEAN = (4 + 4 + 1 + 5 + 5 + 2 + 3 + 2 + 5 + 1 + 3 + 2 + 4 + 3) / 14
TRUST = {"predictable": 1, "dependable": 2, "faith_future": 4, "overall": 4}
TRUST_MEAN = (1 + 2 + 4 + 4) / 4


# --- data ---------------------------------------------------------------------------------
def study_dir(tmp: Path) -> Path:
    """The shipped studies, with NARS (reverse-keyed items) added to the demo."""
    folder = tmp / "studies"
    shutil.copytree(Settings().study_dir, folder)
    demo = folder / "demo.yaml"
    demo.write_text(demo.read_text().replace("pre_study: [demographics]",
                                             "pre_study: [demographics, nars]"))
    return folder


def drive(client: TestClient, slug: str, pid: str, *, bot: bool = False,
          answers: Mapping[str, Mapping[str, Any]] | None = None, agree: bool = True,
          rounds: int | None = None, until: str | None = None) -> dict[str, str]:
    """Like walker.walk, with chosen answers; stops at page ``until`` or at the round after
    ``rounds`` played rounds. Returns the auth headers."""
    entry = client.post(f"/api/v1/studies/{slug}/participants",
                        json={"recruitment": {"PROLIFIC_PID": pid}, "bot": bot})
    assert entry.status_code == 201, entry.text
    headers = {"Authorization": f"Bearer {entry.json()['token']}"}
    page, played = entry.json()["page"], 0
    while page["kind"] not in ("complete", until):
        kind = page["kind"]
        if kind == "consent":
            reply = client.post("/api/v1/me/consent", json={"agree": agree}, headers=headers)
            if not agree:
                return headers
        elif kind == "questionnaire":
            instrument = page["instrument"]
            given = {**valid_answers(instrument), **(answers or {}).get(instrument["id"], {})}
            reply = client.post(f"/api/v1/me/questionnaires/{instrument['id']}",
                                json={"answers": given}, headers=headers)
        elif kind == "round":
            if played == rounds:
                return headers
            play_round(client, page, headers)
            played += 1
            reply = client.post("/api/v1/me/continue", headers=headers)
        elif kind == "ranking":
            ids = [c["id"] for c in page["conditions"]]
            reply = client.post("/api/v1/me/ranking", json={"ranking": ids,
                                                            "confirm_unchanged": True},
                                headers=headers)
        else:
            page = answer_page(client, page, headers)
            continue
        assert reply.status_code == 200, reply.text
        page = reply.json()
    return headers


@dataclass
class Walked:
    url: str
    client: TestClient
    sessions: sessionmaker[Session]
    ids: dict[str, str]  # role -> participant_id


def _public_ids(sessions: sessionmaker[Session]) -> dict[str, str]:
    with sessions() as session:
        rows = session.execute(select(Participant.external_id, Participant.public_id))
        return {str(external): public for external, public in rows}


@pytest.fixture(scope="module", params=BACKENDS)
def walked(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
           ) -> Iterator[Walked]:
    tmp = tmp_path_factory.mktemp(f"export-{request.param}")
    urls = database_url(request.param, tmp)
    url = next(urls)
    settings = Settings(database_url=url, planner_workers=0, study_dir=study_dir(tmp))
    try:
        with TestClient(create_app(settings)) as client:
            walk(client, "demo", {"PROLIFIC_PID": "pid-plain"})
            special = drive(client, "demo", "@evil",
                            answers={"demographics": DEMOGRAPHICS, "nars": NARS,
                                     "trust": TRUST}, until="complete")
            for page, detail in (("-2+3", {"ms": 1200}), ("round", {"note": "=1+1"})):
                logged = client.post("/api/v1/me/events", headers=special, json={
                    "kind": "focus_lost", "page": page, "detail": detail})
                assert logged.status_code == 204
            drive(client, "demo", "pid-bot", bot=True)
            drive(client, "demo", "pid-declined", agree=False)
            quitter = drive(client, "demo", "pid-withdrawn", rounds=1)
            assert client.post("/api/v1/me/withdraw", headers=quitter).status_code == 200
            drive(client, "demo", "pid-pilot", until="instructions")
            drive(client, "evaluation", "pid-other", until="instructions")
            sessions = client.app.state.study.sessions  # type: ignore[attr-defined]
            with sessions.begin() as session:  # pilot mode is a study setting; set it here
                session.execute(update(Participant).where(
                    Participant.external_id == "pid-pilot").values(is_pilot=True))
            yield Walked(url, client, sessions, _public_ids(sessions))
    finally:
        next(urls, None)  # past its yield: the PostgreSQL schema is dropped


# --- reading an export back ---------------------------------------------------------------
def read_csv(path: Path) -> list[dict[str, str]]:
    with path.open(newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


def parse_cell(kind: str, cell: str) -> Any:
    """A cell read by its codebook type (raises if it does not fit)."""
    if cell == "":
        return None
    if kind == "integer":
        return int(cell)
    if kind == "number":
        number = float(cell)
        assert math.isfinite(number)
        return number
    if kind == "boolean":
        assert cell in ("true", "false"), cell
        return cell == "true"
    if kind == "datetime":
        return datetime.strptime(cell, "%Y-%m-%dT%H:%M:%SZ")
    return cell


def export_dir(walked: Walked, tmp_path: Path) -> tuple[Path, dict[str, int]]:
    out = tmp_path / "export"
    with walked.sessions() as session:
        counts = write_directory(session, "demo", out)
    return out, counts


def included(walked: Walked, *roles: str) -> set[str]:
    return {walked.ids[role] for role in roles}


def expected_keys(session: Session, people: set[str]) -> dict[str, set[Any]]:
    """What the database holds for these participants, keyed as the files are."""
    p = Participant
    qr = QuestionnaireResponse
    answers = session.execute(select(p.public_id, qr.instrument, qr.context, qr.item_id,
                                     qr.value).join(p).where(p.public_id.in_(people))).all()
    return {
        "rounds": set(session.scalars(select(Round.id).join(p).where(p.public_id.in_(people)))),
        "steps": set(session.scalars(select(Step.id).join(Round).join(p)
                                     .where(p.public_id.in_(people)))),
        "items": {tuple(a[:4]) for a in answers if a.instrument != "ranking"},
        "rankings": {(a.public_id, a.item_id, int(a.value)) for a in answers
                     if a.instrument == "ranking"},
        "events": set(session.scalars(select(Event.id).join(p).where(p.public_id.in_(people)))),
    }


PEOPLE = ("pid-plain", "@evil", "pid-declined", "pid-withdrawn")


def test_an_export_reads_back_as_the_database_and_its_codebook_say(
        walked: Walked, tmp_path: Path) -> None:
    out, counts = export_dir(walked, tmp_path)
    assert sorted(p.name for p in out.iterdir()) == sorted(FILE_NAMES)
    codebook = read_csv(out / "codebook.csv")
    described = {(row["file"], row["column"]): row for row in codebook}
    tables: dict[str, list[dict[str, str]]] = {}
    for name in (*TABLES, "codebook"):
        path = out / f"{name}.csv"
        rows = read_csv(path)
        frame = pd.read_csv(path)  # no options
        with path.open(newline="", encoding="utf-8") as handle:
            header = next(csv.reader(handle))
        assert header == [c.name for c in FILES[name]]
        assert list(frame.columns) == header and len(frame) == len(rows)
        assert counts[f"{name}.csv"] == len(rows)
        for column in header:
            entry = described[(f"{name}.csv", column)]
            assert entry["description"]
            allowed = entry["allowed_values"].split(";") if entry["allowed_values"] else []
            for row in rows:
                parse_cell(entry["type"], row[column])
                assert not allowed or row[column] in ("", *allowed), (name, column, row)
        tables[name] = rows
    assert len(codebook) == sum(len(columns) for columns in FILES.values())

    people = included(walked, *PEOPLE)
    assert {r["participant_id"] for r in tables["participants"]} == people
    with walked.sessions() as session:
        expected = expected_keys(session, people)
    assert {int(r["round_id"]) for r in tables["rounds"]} == expected["rounds"]
    assert {int(r["step_id"]) for r in tables["steps"]} == expected["steps"]
    assert {(r["participant_id"], r["instrument"], r["context"], r["item_id"])
            for r in tables["questionnaire_items"]} == expected["items"]
    assert {(r["participant_id"], r["condition_id"], int(r["rank"]))
            for r in tables["rankings"]} == expected["rankings"]
    assert {int(r["event_id"]) for r in tables["events"]} == expected["events"]
    assert all(expected.values()), "every table should have rows to compare"
    for name in ("rounds", "steps", "questionnaire_items", "questionnaire_scores",
                 "rankings", "events"):
        assert {r["participant_id"] for r in tables[name]} <= people, name
    round_ids = {r["round_id"] for r in tables["rounds"]}
    assert {r["round_id"] for r in tables["steps"]} <= round_ids
    owners = {r["round_id"]: r["participant_id"] for r in tables["rounds"]}
    assert all(owners[s["round_id"]] == s["participant_id"] for s in tables["steps"])
    status = {r["participant_id"]: r["status"] for r in tables["participants"]}
    assert status[walked.ids["pid-declined"]] == "declined"
    assert status[walked.ids["pid-withdrawn"]] == "withdrawn"
    assert status[walked.ids["@evil"]] == "completed"


def test_scale_scores_are_the_hand_computed_means(walked: Walked) -> None:
    me = walked.ids["@evil"]
    with walked.sessions() as session:
        scores = [s for s in iter_rows(session, "demo", "questionnaire_scores")
                  if s["participant_id"] == me]
        rounds = {r["round_index"]: r for r in iter_rows(session, "demo", "rounds")
                  if r["participant_id"] == me}
        items = {(i["instrument"], i["item_id"]): i
                 for i in iter_rows(session, "demo", "questionnaire_items")
                 if i["participant_id"] == me and i["context"] == "pre_study"}
    nars = [s for s in scores if s["instrument"] == "nars"]
    assert len(nars) == 1 and nars[0]["n_items"] == 14 and nars[0]["context"] == "pre_study"
    assert nars[0]["score"] == pytest.approx(NARS_MEAN)
    assert nars[0]["score"] != pytest.approx(sum(NARS.values()) / 14)  # reversal matters
    trust = [s for s in scores if s["instrument"] == "trust"]
    mains = [r for r in rounds.values() if r["kind"] == "main"]
    assert len(trust) == len(mains) == 2
    for score in trust:
        assert score["score"] == pytest.approx(TRUST_MEAN) and score["n_items"] == 4
        assert score["context"] == f"round_{score['round_index']}"
        assert score["condition_id"] == rounds[score["round_index"]]["condition_id"]
    assert not [s for s in scores if s["instrument"] == "demographics"]
    assert items[("nars", "nars_01")]["scored"] == 4.0
    assert items[("nars", "nars_01")]["reverse_keyed"] is True
    assert items[("nars", "nars_02")]["reverse_keyed"] is False


def test_free_text_is_neutralised_and_numbers_are_left_alone(
        walked: Walked, tmp_path: Path) -> None:
    out, _ = export_dir(walked, tmp_path)
    items = read_csv(out / "questionnaire_items.csv")
    me = walked.ids["@evil"]
    typed = [r["value"] for r in items
             if r["item_id"] == "gender_self_description" and r["participant_id"] == me]
    assert typed == ["'" + HYPERLINK]
    people = {r["external_id"] for r in read_csv(out / "participants.csv")}
    assert "'@evil" in people and "@evil" not in people
    pages = {r["page"] for r in read_csv(out / "events.csv")}
    assert pages == {"'-2+3", "round"}
    rewards = [r["reward"] for r in read_csv(out / "steps.csv")]
    assert any(cell.startswith("-") for cell in rewards)
    frame = pd.read_csv(out / "steps.csv")
    assert frame["reward"].dtype.kind == "f" and frame["reward"].min() < 0
    with walked.sessions() as session:  # the rows themselves keep what was typed
        values = [r["value"] for r in iter_rows(session, "demo", "questionnaire_items")
                  if r["item_id"] == "gender_self_description" and r["participant_id"] == me]
    assert values == [HYPERLINK]


@pytest.mark.parametrize(("bots", "pilots", "extra"), [
    (False, False, ()), (True, False, ("pid-bot",)), (False, True, ("pid-pilot",)),
    (True, True, ("pid-bot", "pid-pilot"))])
def test_bots_and_pilots_are_exported_only_when_asked_for(
        walked: Walked, bots: bool, pilots: bool, extra: tuple[str, ...]) -> None:
    with walked.sessions() as session:
        people = {r["participant_id"]: r for r in iter_rows(
            session, "demo", "participants", include_bots=bots, include_pilots=pilots)}
        owners = {r["participant_id"] for table in TABLES[1:] for r in iter_rows(
            session, "demo", table, include_bots=bots, include_pilots=pilots)}
    assert set(people) == included(walked, *PEOPLE, *extra)
    assert owners <= set(people)
    assert walked.ids["pid-other"] not in owners  # another study's participant
    if bots:
        assert people[walked.ids["pid-bot"]]["is_bot"] is True
        assert walked.ids["pid-bot"] in owners  # with rounds, steps and answers


def test_iter_rows_gives_the_codebook_columns_and_refuses_unknown_names(
        walked: Walked) -> None:
    with walked.sessions() as session:
        for table in TABLES:
            rows = list(iter_rows(session, "demo", table))
            assert rows, table
            assert all(list(r) == [c.name for c in FILES[table]] for r in rows)
        with pytest.raises(InvalidRequest):
            iter_rows(session, "demo", "secrets")
        with pytest.raises(NotFound):
            iter_rows(session, "no-such-study", "participants")


def test_the_zip_stream_holds_the_same_files(walked: Walked, tmp_path: Path) -> None:
    out, _ = export_dir(walked, tmp_path)
    with walked.sessions() as session:
        chunks = list(stream_zip(session, "demo"))
    assert len(chunks) > len(FILE_NAMES)  # handed on piece by piece
    with zipfile.ZipFile(io.BytesIO(b"".join(chunks))) as archive:
        assert archive.testzip() is None
        assert archive.namelist() == list(FILE_NAMES)
        for name in FILE_NAMES:
            assert archive.read(name) == (out / name).read_bytes(), name


def test_an_unknown_study_is_not_found_and_nothing_is_written(
        walked: Walked, tmp_path: Path) -> None:
    with walked.sessions() as session:
        with pytest.raises(NotFound) as error:
            write_directory(session, "nope", tmp_path / "out")
        assert error.value.code == "unknown_study"
        with pytest.raises(NotFound):
            stream_zip(session, "nope")  # before the first byte
    assert list(tmp_path.iterdir()) == []


def test_a_non_empty_output_directory_is_refused_unless_forced(
        walked: Walked, tmp_path: Path) -> None:
    out = tmp_path / "export"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    with walked.sessions() as session, pytest.raises(Conflict, match="not empty"):
        write_directory(session, "demo", out)
    assert [p.name for p in out.iterdir()] == ["notes.txt"]
    assert [p.name for p in tmp_path.iterdir()] == ["export"]  # no partial files left
    with walked.sessions() as session:
        counts = write_directory(session, "demo", out, force=True)
    assert sorted(p.name for p in out.iterdir()) == sorted([*FILE_NAMES, "notes.txt"])
    assert counts["participants.csv"] == len(PEOPLE)
    assert [p.name for p in tmp_path.iterdir()] == ["export"]


def test_the_cli_exports_and_reports_bad_input(walked: Walked, tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    base = ["--study", "demo", "--out", str(tmp_path), "--database-url", walked.url]
    assert main(base) == 0
    printed = capsys.readouterr().out
    assert re.search(rf"participants\.csv +{len(PEOPLE)} rows\n", printed), printed
    assert (tmp_path / "demo" / "steps.csv").is_file()
    before = (tmp_path / "demo" / "participants.csv").stat().st_mtime_ns
    assert main(base) == 2
    assert "--force" in capsys.readouterr().err
    assert (tmp_path / "demo" / "participants.csv").stat().st_mtime_ns == before
    assert main([*base, "--force", "--include-bots"]) == 0
    assert re.search(rf"participants\.csv +{len(PEOPLE) + 1} rows\n", capsys.readouterr().out)
    assert main([*base, "--zip"]) == 0
    with zipfile.ZipFile(tmp_path / "demo-export.zip") as archive:
        assert archive.namelist() == list(FILE_NAMES)
    capsys.readouterr()
    assert main(["--study", "nope", "--out", str(tmp_path), "--database-url", walked.url]) == 2
    assert "no study called 'nope'" in capsys.readouterr().err


def test_the_cli_refuses_a_database_it_cannot_read(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    missing = tmp_path / "nowhere" / "study.db"
    out = ["--study", "demo", "--out", str(tmp_path / "out")]
    assert main([*out, "--database-url", f"sqlite:///{missing}"]) == 2
    assert "no database file" in capsys.readouterr().err
    assert not missing.parent.exists()  # not created by looking
    junk = tmp_path / "junk.db"
    junk.write_text("this is not a database\n" * 100)
    assert main([*out, "--database-url", f"sqlite:///{junk}"]) == 2
    assert "cannot read the study database" in capsys.readouterr().err
    assert main([*out, "--database-url", "postgresql://nobody@127.0.0.1:9/none"]) == 2
    assert "cannot read the study database" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
    assert "examples:" in build_parser().format_help()
