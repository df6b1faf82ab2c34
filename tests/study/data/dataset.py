"""A study's data to export, made the way participants make it: over the HTTP API, on a fresh
SQLite file or PostgreSQL schema (tests.dbs). Shared by the export tests; not a test module.

The demo study is copied with NARS (reverse-keyed items) added to the pre-study
questionnaires, an answer time of 50 ms for Robot A (so what participants wait differs from
what the robot computes) and a bonus rule. The participants: two who complete it (one with a
Prolific-style id), one whose answers and events hold spreadsheet formulas, a bot, a pilot, one
who declined, one who withdrew after a round, one excluded by the experimenter, one erased
(personal fields left in the database, so the export must blank them), and one of another
study.
"""

from __future__ import annotations

import csv
import shutil
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from fastapi.testclient import TestClient
from sqlalchemy import select, update
from sqlalchemy.orm import Session, sessionmaker

from backend.api.app import create_app
from backend.db import audit_repo
from backend.db.models import Participant
from backend.settings import Settings
from tests.api.walker import answer_page, play_round, valid_answers, walk
from tests.dbs import database_url

HYPERLINK = '=HYPERLINK("x")'
DEMOGRAPHICS = {"age": 34, "gender": "self_describe", "gender_self_description": HYPERLINK}
NARS = {"nars_01": 2, "nars_02": 4, "nars_03": 1, "nars_04": 5, "nars_05": 1, "nars_06": 4,
        "nars_07": 3, "nars_08": 2, "nars_09": 5, "nars_10": 1, "nars_11": 3, "nars_12": 2,
        "nars_13": 4, "nars_14": 3}
# by hand: nars_01, nars_05 and nars_06 are reverse-keyed (6 - answer): 4, 5, 2
NARS_MEAN = (4 + 4 + 1 + 5 + 5 + 2 + 3 + 2 + 5 + 1 + 3 + 2 + 4 + 3) / 14
TRUST = {"predictable": 1, "dependable": 2, "faith_future": 4, "overall": 4}
TRUST_MEAN = (1 + 2 + 4 + 4) / 4
PROLIFIC_PID = "5f2b9c0e1a2b3c4d5e6f7a8b"
HOLD_S = 0.05
BONUS = {"measure": "total_score", "per_point": 0.013, "base": 0.25, "min": 0.1, "max": 3.0,
         "currency": "GBP"}
EXCLUDED_REASON = "=answered at random (checked by hand)"
# who is in a default export (no bots, no pilots), by recruitment id
PEOPLE = ("pid-plain", "@evil", PROLIFIC_PID, "pid-declined", "pid-withdrawn", "pid-excluded",
          "pid-erased")
COMPLETED = ("pid-plain", "@evil", PROLIFIC_PID)


def study_dir(tmp: Path, *, bonus: Mapping[str, Any] | None = None) -> Path:
    """The shipped studies, the demo with NARS, a 50 ms answer time for the demo robot and (unless
    ``bonus`` is empty) a bonus rule."""
    folder = tmp / "studies"
    shutil.copytree(Settings().study_dir, folder)
    demo = folder / "demo.yaml"
    text = demo.read_text().replace("pre_study: [demographics]",
                                    "pre_study: [demographics, nars]")
    # on the demo robot: a main-round hold must be the same for every robot (issue 19)
    robot = '    label: "Demo robot"\n    policy: heuristic\n    style: interrupt_explain\n'
    text = text.replace(robot, f"{robot}    min_decision_time_s: {HOLD_S}\n", 1)
    assert f"min_decision_time_s: {HOLD_S}" in text
    rule = BONUS if bonus is None else bonus
    if rule:
        text += "\nbonus:\n" + "".join(f"  {k}: {v}\n" for k, v in rule.items())
    demo.write_text(text)
    return folder


def drive(client: TestClient, slug: str, pid: str, *,
          answers: Mapping[str, Mapping[str, Any]] | None = None, agree: bool = True,
          rounds: int | None = None, until: str | None = None) -> dict[str, str]:
    """Like walker.walk, with chosen answers; stops at page ``until`` or at the round after
    ``rounds`` played rounds. Returns the auth headers."""
    entry = client.post(f"/api/v1/studies/{slug}/participants",
                        json={"recruitment": {"PROLIFIC_PID": pid}})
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
            keys = [c["key"] for c in page["conditions"]]
            reply = client.post("/api/v1/me/ranking", json={"ranking": keys,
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
    ids: dict[str, str]  # recruitment id -> participant_id
    tmp: Path

    def included(self, *pids: str) -> set[str]:
        return {self.ids[pid] for pid in pids}


def _mark(sessions: sessionmaker[Session], pid: str, **values: Any) -> None:
    with sessions.begin() as session:  # what the admin site (or an entry key) would set
        session.execute(update(Participant).where(Participant.external_id == pid)
                        .values(**values))


def populate(client: TestClient) -> sessionmaker[Session]:
    walk(client, "demo", {"PROLIFIC_PID": "pid-plain"})
    special = drive(client, "demo", "@evil", until="complete",
                    answers={"demographics": DEMOGRAPHICS, "nars": NARS, "trust": TRUST})
    for page, detail in (("-2+3", {"ms": 1200}), ("round", {"note": "=1+1"})):
        logged = client.post("/api/v1/me/events", headers=special,
                             json={"kind": "focus_lost", "page": page, "detail": detail})
        assert logged.status_code == 204
    walk(client, "demo", {"PROLIFIC_PID": PROLIFIC_PID})
    for pid in ("pid-bot", "pid-excluded", "pid-erased"):
        walk(client, "demo", {"PROLIFIC_PID": pid})
    drive(client, "demo", "pid-declined", agree=False)
    quitter = drive(client, "demo", "pid-withdrawn", rounds=1)
    assert client.post("/api/v1/me/withdraw", headers=quitter).status_code == 200
    drive(client, "demo", "pid-pilot", until="instructions")
    drive(client, "evaluation", "pid-other", until="instructions")
    sessions: sessionmaker[Session] = client.app.state.study.sessions  # type: ignore[attr-defined]
    now = datetime.now(UTC)
    _mark(sessions, "pid-bot", is_bot=True)
    _mark(sessions, "pid-pilot", is_pilot=True)
    _mark(sessions, "pid-excluded", status="excluded", excluded_reason=EXCLUDED_REASON,
          excluded_at=now, excluded_by="admin", ended_at=now)
    _mark(sessions, "pid-erased", erased_at=now)
    with sessions.begin() as session:
        erased = session.scalar(select(Participant.public_id)
                                .where(Participant.external_id == "pid-erased"))
        audit_repo.append(session, actor="admin", action="erase", study_slug="demo",
                          target=erased, detail={"data_deleted": False})
    return sessions


def walked_study(backend: str, tmp: Path) -> Iterator[Walked]:
    """A populated study on ``backend``: yields once, then drops the database."""
    urls = database_url(backend, tmp)
    url = next(urls)
    settings = Settings(database_url=url, planner_workers=0, study_dir=study_dir(tmp))
    try:
        with TestClient(create_app(settings)) as client:
            sessions = populate(client)
            with sessions() as session:
                rows = session.execute(select(Participant.external_id, Participant.public_id))
                ids = {str(external): public for external, public in rows}
            yield Walked(url, client, sessions, ids, tmp)
    finally:
        next(urls, None)  # past its yield: the PostgreSQL schema is dropped


def read_csv(path: Path) -> list[dict[str, str]]:
    with path.open(newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


def files_in(folder: Path) -> set[str]:
    """Every file under ``folder``, as paths relative to it."""
    return {p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file()}
