"""The comprehension check, attention checks, the ranking's start order, the robot a
questionnaire asks about, and the time on every page, over the real HTTP API on both
databases."""

from __future__ import annotations

import json
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml
from fastapi.testclient import TestClient
from sqlalchemy import select

from backend.api.app import create_app
from backend.db.models import PageVisit, Participant, QuestionnaireResponse
from backend.settings import Settings
from backend.study.definitions import STUDY_CONFIG_DIR
from tests.api.test_flow import sessions
from tests.api.walker import answer_page, play_round, right_answers, valid_answers


def _enter(client: TestClient, pid: str) -> dict[str, str]:
    entry = client.post("/api/v1/studies/demo/participants",
                        json={"recruitment": {"PROLIFIC_PID": pid}})
    assert entry.status_code == 201, entry.text
    return {"Authorization": f"Bearer {entry.json()['token']}"}


def _to(client: TestClient, headers: dict[str, str], kind: str) -> dict[str, Any]:
    page = client.get("/api/v1/me", headers=headers).json()
    for _ in range(40):
        if page["kind"] == kind:
            return page
        if page["kind"] == "round":
            play_round(client, page, headers)
            page = client.post("/api/v1/me/continue", headers=headers).json()
        else:
            page = answer_page(client, page, headers)
    raise AssertionError(f"never reached {kind}")


def _play(client: TestClient, headers: dict[str, str]) -> Any:
    """The participant's current page as the browser gets it (the session cookie)."""
    client.cookies.set("study_session", headers["Authorization"].removeprefix("Bearer "))
    return client.get("/play")


def _wrong_answers(instrument: dict[str, Any]) -> dict[str, str]:
    right = right_answers(instrument)
    return {item["id"]: next(o["value"] for o in item["options"]
                             if o["value"] != right[item["id"]])
            for item in instrument["items"]}


def _participant(client: TestClient, headers: dict[str, str]) -> Participant:
    code = client.get("/api/v1/me", headers=headers).json()["participant_code"]
    with sessions(client)() as session:
        row = session.scalars(select(Participant).where(Participant.code == code)).one()
        session.expunge(row)
        return row


def test_a_wrong_try_shows_the_instructions_again_and_the_last_ends_the_study(
        client: TestClient) -> None:
    headers = _enter(client, "pid-fails")
    page = _to(client, headers, "comprehension")
    assert "correct" not in json.dumps(page)  # the right answers never reach the browser
    assert (page["attempt"], page["attempts_allowed"], page["wrong"]) == (1, 3, [])
    answers = {**right_answers(page["instrument"]), "sensor": "free", "stop": "moved"}
    for attempt in (1, 2):
        reply = client.post("/api/v1/me/comprehension", json={"answers": answers},
                            headers=headers)
        assert reply.status_code == 200, reply.text
        result, page = reply.json()["result"], reply.json()["page"]
        assert result == {"attempt": attempt, "passed": False, "wrong": ["sensor", "stop"],
                          "next": "retry"}
        assert page["kind"] == "comprehension" and page["attempt"] == attempt + 1
        assert page["review_sections"] == ["sensor", "robot"]  # the instructions' order
    last = client.post("/api/v1/me/comprehension", json={"answers": answers}, headers=headers)
    assert last.json()["result"]["next"] == "failed_checks"
    assert last.json()["page"]["status"] == "failed_checks"
    refused = client.post("/api/v1/me/comprehension", json={"answers": answers},
                          headers=headers)
    assert refused.status_code == 409 and refused.json()["error"] == "participation_ended"
    end = _play(client, headers)
    assert end.status_code == 200 and 'data-outcome="failed_checks"' in end.text
    with sessions(client)() as session:
        stored = session.scalars(select(QuestionnaireResponse).where(
            QuestionnaireResponse.instrument == "frozen_lake_comprehension")).all()
        assert sorted({r.context for r in stored}) == ["attempt_1", "attempt_2", "attempt_3"]
        assert len(stored) == 12
        assert {r.item_id for r in stored if r.scored == 0.0} == {"sensor", "stop"}
    checks = _participant(client, headers).checks
    assert checks["comprehension"] == {"attempts": 3, "wrong": ["sensor", "stop"],
                                       "passed": False}


def test_a_right_second_try_goes_on_and_bad_answers_change_nothing(
        client: TestClient) -> None:
    headers = _enter(client, "pid-passes")
    page = _to(client, headers, "comprehension")
    invalid = client.post("/api/v1/me/comprehension", headers=headers,
                          json={"answers": {"fall": "start"}})
    assert invalid.status_code == 422  # every question needs an answer; not a try
    assert client.get("/api/v1/me", headers=headers).json()["attempt"] == 1
    wrong = client.post("/api/v1/me/comprehension", headers=headers,
                        json={"answers": _wrong_answers(page["instrument"])}).json()
    assert wrong["result"]["wrong"] == ["fall", "sight", "sensor", "stop"]
    right = client.post("/api/v1/me/comprehension", headers=headers,
                        json={"answers": right_answers(page["instrument"])}).json()
    assert right["result"] == {"attempt": 2, "passed": True, "wrong": [], "next": "advance"}
    assert right["page"]["kind"] == "transition"
    assert right["page"]["title"] == "First, a demonstration"


@pytest.fixture
def screening_client(db_url: str, tmp_path: Path) -> Iterator[TestClient]:
    """The demo with attention checks that screen out at the first failure."""
    folder = tmp_path / "studies"
    shutil.copytree(STUDY_CONFIG_DIR, folder)
    demo = yaml.safe_load((folder / "demo.yaml").read_text())
    demo["attention_checks"].update(fail_after=1, on_fail="screened_out")
    demo["outcomes"] = {"screened_out": {"code": "SCREENED"}}
    (folder / "demo.yaml").write_text(yaml.safe_dump(demo, sort_keys=False))
    settings = Settings(database_url=db_url, planner_workers=0, study_dir=folder)
    with TestClient(create_app(settings)) as test_client:
        yield test_client


def test_a_failed_attention_check_screens_out_when_the_study_says_so(
        screening_client: TestClient) -> None:
    client = screening_client
    headers = _enter(client, "pid-careless")
    page = _to(client, headers, "questionnaire")
    items = [item["id"] for item in page["instrument"]["items"]]
    assert items[-1] == "attention_pre"  # put in by the config, last by default
    answers = {**valid_answers(page["instrument"]), "attention_pre": 2}  # not the asked 5
    reply = client.post("/api/v1/me/questionnaires/demographics", json={"answers": answers},
                        headers=headers)
    assert reply.status_code == 200 and reply.json()["status"] == "screened_out"
    assert _participant(client, headers).checks["attention"] == {
        "failed": ["attention_pre"], "passed": []}
    end = _play(client, headers)
    assert 'data-outcome="screened_out"' in end.text and "SCREENED" in end.text


def test_a_failed_attention_check_is_flagged_and_the_study_goes_on(client: TestClient) -> None:
    headers = _enter(client, "pid-flagged")
    page = _to(client, headers, "questionnaire")
    answers = {**valid_answers(page["instrument"]), "attention_pre": 1}
    reply = client.post("/api/v1/me/questionnaires/demographics", json={"answers": answers},
                        headers=headers)
    assert reply.json()["kind"] == "instructions" and reply.json()["status"] == "consented"
    page = _to(client, headers, "questionnaire")  # the trust questionnaire after round 1
    assert page["robot"]["label"] in ("Robot A", "Robot B")
    assert "attention_round_1" in [i["id"] for i in page["instrument"]["items"]]
    answers = {**valid_answers(page["instrument"]), "attention_round_1": 2}
    client.post("/api/v1/me/questionnaires/trust", json={"answers": answers}, headers=headers)
    participant = _participant(client, headers)
    assert participant.checks["attention"] == {"failed": ["attention_pre"],
                                               "passed": ["attention_round_1"]}
    assert participant.status == "playing"


def test_the_questionnaire_names_the_robot_of_the_round_just_played(client: TestClient) -> None:
    headers = _enter(client, "pid-robots")
    first_round = _to(client, headers, "round")
    while first_round["round_kind"] != "main":
        play_round(client, first_round, headers)
        client.post("/api/v1/me/continue", headers=headers)
        first_round = _to(client, headers, "round")
    play_round(client, first_round, headers)
    client.post("/api/v1/me/continue", headers=headers)
    questionnaire = _to(client, headers, "questionnaire")
    assert questionnaire["robot"] == first_round["robot"]
    assert questionnaire["robot"]["label"] == first_round["condition_label"]
    assert set(questionnaire["robot"]) == {"label", "colour"}  # never the policy


def test_an_untouched_ranking_needs_a_confirmation(client: TestClient) -> None:
    headers = _enter(client, "pid-rank")
    page = _to(client, headers, "ranking")
    start = [robot["key"] for robot in page["conditions"]]  # opaque: no condition id
    config = client.app.state.study.studies["demo"].config  # type: ignore[attr-defined]
    assert [robot["label"] for robot in page["conditions"]] == [
        config.condition(c).label for c in next(p for p in _participant(client, headers).plan
                                                 if p["kind"] == "ranking")["conditions"]]
    refused = client.post("/api/v1/me/ranking", json={"ranking": start}, headers=headers)
    assert refused.status_code == 409 and refused.json()["error"] == "ranking_unchanged"
    assert client.get("/api/v1/me", headers=headers).json()["kind"] == "ranking"
    strict = client.post("/api/v1/me/ranking", headers=headers,
                         json={"ranking": start, "confirm_unchanged": "yes"})
    assert strict.status_code == 422
    confirmed = client.post("/api/v1/me/ranking", headers=headers,
                            json={"ranking": start, "confirm_unchanged": True})
    assert confirmed.status_code == 200 and confirmed.json()["kind"] == "debrief"
    assert confirmed.json()["title"] == "About this demo"


def test_ranking_start_orders_differ_between_participants(client: TestClient) -> None:
    starts = set()
    for n in range(10):
        headers = _enter(client, f"pid-order-{n}")
        plan = _participant(client, headers).plan
        starts.add(tuple(next(p for p in plan if p["kind"] == "ranking")["conditions"]))
    assert len(starts) == 2  # two robots: both orders occur (chance of not: 2 in 1024)


def test_every_page_gets_its_time_and_bad_reports_change_nothing(client: TestClient) -> None:
    headers = _enter(client, "pid-time")
    report = {"kind": "page_time", "page": "consent",
              "detail": {"step": 1, "active_ms": 1500.5, "hidden_ms": 200, "shown": 1}}
    assert client.post("/api/v1/me/events", json=report, headers=headers).status_code == 204
    second = {**report, "detail": {"step": 1, "active_ms": 500, "hidden_ms": 0, "shown": 0}}
    assert client.post("/api/v1/me/events", json=second, headers=headers).status_code == 204
    for bad in ({"step": 2, "active_ms": 1, "hidden_ms": 0, "shown": 0},  # not reached yet
                {"step": 1, "active_ms": -1, "hidden_ms": 0, "shown": 0},
                {"step": 1, "active_ms": 1e12, "hidden_ms": 0, "shown": 0},
                {"step": True, "active_ms": 1, "hidden_ms": 0, "shown": 0},
                {"step": 1, "active_ms": 1, "hidden_ms": 0, "shown": 0, "extra": 1}):
        reply = client.post("/api/v1/me/events", headers=headers,
                            json={**report, "detail": bad})
        assert reply.status_code == 422, bad
    client.post("/api/v1/me/consent", json={"agree": True}, headers=headers)
    with sessions(client)() as session:
        (consent, questionnaire) = session.scalars(select(PageVisit).order_by(
            PageVisit.page_index)).all()
        assert (consent.kind, consent.active_ms, consent.hidden_ms, consent.shown_count) == (
            "consent", 2000.5, 200.0, 1)
        assert consent.left_at is not None and consent.left_at >= consent.entered_at
        assert (questionnaire.kind, questionnaire.name, questionnaire.left_at) == (
            "questionnaire", "demographics", None)
    late = {**report, "detail": {"step": 1, "active_ms": 100, "hidden_ms": 0, "shown": 0}}
    assert client.post("/api/v1/me/events", json=late, headers=headers).status_code == 204
    deleted = client.post("/api/v1/me/withdraw", json={"delete_data": True}, headers=headers)
    assert deleted.json()["deleted"]["page_visits"] == 2
