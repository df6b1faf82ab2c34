"""A participant walks the demo study over HTTP, on SQLite and on PostgreSQL."""

from __future__ import annotations

import json
from typing import Any

from fastapi.testclient import TestClient
from sqlalchemy import func, select

from backend.api.app import create_app
from backend.db.models import Event, Participant, QuestionnaireResponse, Round, Step
from backend.domain import Game, RoundParams, WorldState
from backend.domain.grid import cells_of
from backend.settings import Settings
from backend.study.decisions.engine import grid_for
from tests.api.walker import answer_page, greedy_move, walk

# anything that would tell the participant the truth or the robot's mind
HIDDEN_KEYS = {"slippery", "true_slippery", "robot_believed", "belief", "policy_state", "world",
               "map", "map_name", "seed", "decision_info", "human_errors", "robot_errors",
               "action_values", "visit_counts", "settings", "policy", "planner"}


def keys_of(value: Any) -> set[str]:
    if isinstance(value, dict):
        return set(value) | {k for v in value.values() for k in keys_of(v)}
    if isinstance(value, list):
        return {k for v in value for k in keys_of(v)}
    return set()


def sessions(client: TestClient) -> Any:
    return client.app.state.study.sessions  # type: ignore[attr-defined]


def test_a_participant_completes_the_demo_study(client: TestClient) -> None:
    done, headers, seen = walk(client, "demo", {"PROLIFIC_PID": "pid-1", "STUDY_ID": "s1"})
    assert done["completion_code"]
    assert done["redirect_url"] is None or done["completion_code"] in done["redirect_url"]
    kinds = [p["kind"] for p in seen if "kind" in p]
    assert kinds[0] == "consent" and kinds[-1] == "complete"
    assert "ranking" in kinds and "instructions" in kinds
    with sessions(client)() as session:
        participant = session.scalars(select(Participant)).one()
        assert participant.status == "completed"
        assert participant.recruitment == {"PROLIFIC_PID": "pid-1", "STUDY_ID": "s1"}
        rounds = session.scalars(select(Round).order_by(Round.index)).all()
        assert [r.status for r in rounds] == ["finished"] * len(rounds)
        assert {r.kind for r in rounds} >= {"main"}
        for round_ in rounds:
            steps = session.scalars(select(Step).where(Step.round_id == round_.id)
                                    .order_by(Step.index)).all()
            assert [s.index for s in steps] == list(range(round_.turns))
            assert [s.seq for s in steps] == list(range(1, round_.turns + 1))
            assert steps[-1].steps_after == round_.steps_used
            params = round_.rules
            assert round_.score == params["max_steps"] + sum(s.reward for s in steps)
        ranks = session.scalar(select(func.count()).select_from(QuestionnaireResponse)
                               .where(QuestionnaireResponse.instrument == "ranking"))
        assert ranks == len(participant.condition_order)
    # the completion page stays put
    again = client.get("/api/v1/me", headers=headers).json()
    assert again["kind"] == "complete"


def test_no_participant_response_carries_hidden_information(client: TestClient) -> None:
    _, _, seen = walk(client, "demo")
    text = json.dumps(seen)
    for page in seen:
        assert not keys_of(page) & HIDDEN_KEYS, keys_of(page) & HIDDEN_KEYS
    for name in ("SMALL1", "SMALL2", "SMALL3", "SMALL4", "MAP"):
        assert name not in text
    # the believed-slippery cells are the participant's own knowledge, not the truth
    boards = [p["board"] for p in seen if "board" in p]
    with sessions(client)() as session:
        rounds = {r.id: r for r in session.scalars(select(Round))}
    for shown in boards:
        round_ = rounds[shown["round_id"]]
        game = Game(grid_for(round_.map_name), RoundParams(**round_.rules))
        final = WorldState(*round_.world)
        if shown["done"]:
            assert shown["believed_slippery"] == list(cells_of(game.human_believed(final)))
        unknown_truth = game.grid.slippery & ~game.human_believed(final)
        assert not set(cells_of(unknown_truth)) & set(shown["believed_slippery"])


def _enter(client: TestClient, **recruitment: str) -> dict[str, str]:
    reply = client.post("/api/v1/studies/demo/participants", json={"recruitment": recruitment})
    assert reply.status_code == 201, reply.text
    return {"Authorization": f"Bearer {reply.json()['token']}"}


def _to_first_round(client: TestClient, headers: dict[str, str]) -> dict[str, Any]:
    page = client.post("/api/v1/me/consent", json={"agree": True}, headers=headers).json()
    while page["kind"] != "round":
        page = answer_page(client, page, headers)
    return page


def _move(client: TestClient, headers: dict[str, str], board: dict[str, Any],
          seq: int) -> Any:
    action, direction = greedy_move(board)
    return client.post(f"/api/v1/rounds/{board['round_id']}/actions", headers=headers,
                       json={"seq": seq, "action": action, "direction": direction})


def test_a_repeated_request_applies_once_and_stale_ones_conflict(client: TestClient) -> None:
    headers = _enter(client)
    board = _to_first_round(client, headers)["board"]
    first = _move(client, headers, board, 1)
    assert first.status_code == 200
    repeat = client.post(f"/api/v1/rounds/{board['round_id']}/actions", headers=headers,
                         json={"seq": 1, "action": "move", "direction": "left"})
    assert repeat.status_code == 200 and repeat.json() == first.json()
    skipped = _move(client, headers, first.json()["board"], 5)
    assert skipped.status_code == 409 and skipped.json()["error"] == "stale_sequence"
    assert skipped.json()["detail"] == {"next_seq": 2}
    with sessions(client)() as session:
        assert session.scalar(select(func.count()).select_from(Step)) == 1
    state = client.get(f"/api/v1/rounds/{board['round_id']}", headers=headers).json()
    assert state == first.json()["board"]


def test_every_other_step_is_refused_with_the_current_one(client: TestClient) -> None:
    headers = _enter(client)
    wrong = client.post("/api/v1/me/continue", headers=headers)
    assert wrong.status_code == 409
    assert wrong.json()["detail"]["current"] == "consent"
    ranking = client.post("/api/v1/me/ranking", json={"ranking": []}, headers=headers)
    assert ranking.status_code == 409
    assert client.get("/api/v1/me", headers=headers).json()["kind"] == "consent"


def test_declining_consent_ends_politely_and_keeps_nothing_else(client: TestClient) -> None:
    headers = _enter(client, PROLIFIC_PID="p-decline", SESSION_ID="x")
    reply = client.post("/api/v1/me/consent", json={"agree": False}, headers=headers)
    assert reply.status_code == 200 and reply.json()["status"] == "declined"
    with sessions(client)() as session:
        participant = session.scalars(select(Participant)).one()
        assert participant.recruitment == {} and participant.user_agent is None
        assert session.scalar(select(func.count()).select_from(Round)) == 0
    later = client.post("/api/v1/me/continue", headers=headers)
    assert later.status_code == 409 and later.json()["error"] == "participation_ended"


def test_the_same_recruitment_id_again_resumes_the_first_participation(
        client: TestClient) -> None:
    first = _enter(client, PROLIFIC_PID="same-person")
    client.post("/api/v1/me/consent", json={"agree": True}, headers=first)
    step = client.get("/api/v1/me", headers=first).json()
    again = client.post("/api/v1/studies/demo/participants",
                        json={"recruitment": {"PROLIFIC_PID": "same-person"}})
    assert again.status_code == 200 and again.json()["resumed"] is True
    second = {"Authorization": f"Bearer {again.json()['token']}"}
    assert again.json()["page"]["kind"] == step["kind"] != "consent"  # where they were
    assert client.get("/api/v1/me", headers=second).json()["kind"] == step["kind"]
    # the older session ends: the recruitment id is the key, one browser at a time
    assert client.get("/api/v1/me", headers=first).status_code == 403
    with sessions(client)() as session:
        assert session.scalar(select(func.count()).select_from(Participant)) == 1
    # a finished participation is recognised too: the same person sees their end
    client.post("/api/v1/me/withdraw", headers=second)
    ended = client.post("/api/v1/studies/demo/participants",
                        json={"recruitment": {"PROLIFIC_PID": "same-person"}})
    assert ended.status_code == 200 and ended.json()["resumed"] is True
    with sessions(client)() as session:
        assert session.scalar(select(func.count()).select_from(Participant)) == 1


def test_withdrawing_with_deletion_removes_every_answer_move_and_event(
        client: TestClient) -> None:
    headers = _enter(client, PROLIFIC_PID="leaver", SESSION_ID="s1")
    board = _to_first_round(client, headers)["board"]
    assert _move(client, headers, board, 1).status_code == 200
    client.post("/api/v1/me/events", json={"kind": "page_shown", "page": "round"},
                headers=headers)
    refused = client.post("/api/v1/me/withdraw", json={"delete_data": "yes"}, headers=headers)
    assert refused.status_code == 422  # a strict choice: "yes" deletes nothing
    with sessions(client)() as session:
        assert session.scalar(select(func.count()).select_from(Step)) >= 1
        assert session.scalars(select(Participant)).one().status != "withdrawn"
    reply = client.post("/api/v1/me/withdraw", json={"delete_data": True}, headers=headers)
    assert reply.status_code == 200 and reply.json()["status"] == "withdrawn"
    assert reply.json()["deleted"]["steps"] >= 1 and reply.json()["deleted"]["rounds"] >= 1
    with sessions(client)() as session:
        for table in (Step, Round, QuestionnaireResponse, Event):
            assert session.scalar(select(func.count()).select_from(table)) == 0, table
        participant = session.scalars(select(Participant)).one()
        assert participant.status == "withdrawn" and participant.recruitment == {}
        assert participant.external_id == "leaver"  # still recognised, not a new place


def test_a_restart_resumes_mid_round_exactly(settings: Settings) -> None:
    with TestClient(create_app(settings)) as first:
        headers = _enter(first)
        board = _to_first_round(first, headers)["board"]
        for seq in range(1, 4):
            reply = _move(first, headers, board, seq)
            assert reply.status_code == 200, reply.text
            board = reply.json()["board"]
            if board["done"]:
                break
    with TestClient(create_app(settings)) as second:  # a new process on the same database
        page = second.get("/api/v1/me", headers=headers).json()
        assert page["kind"] == "round" and page["board"] == board
        if not board["done"]:
            reply = _move(second, headers, board, board["next_seq"])
            assert reply.status_code == 200, reply.text


def test_bad_requests_get_clear_errors_and_change_nothing(client: TestClient) -> None:
    headers = _enter(client)
    page = client.post("/api/v1/me/consent", json={"agree": True}, headers=headers).json()
    assert page["kind"] == "questionnaire"
    instrument = page["instrument"]
    bad = client.post(f"/api/v1/me/questionnaires/{instrument['id']}",
                      json={"answers": {"no_such_item": 3}}, headers=headers)
    assert bad.status_code == 422 and bad.json()["error"] == "answers_invalid"
    assert set(bad.json()["detail"]) >= {i["id"] for i in instrument["items"] if i["required"]}
    with sessions(client)() as session:
        assert session.scalar(select(func.count()).select_from(QuestionnaireResponse)) == 0
    assert client.get("/api/v1/me", headers=headers).json()["kind"] == "questionnaire"
    malformed = client.post("/api/v1/me/consent", json={"agree": "perhaps"}, headers=headers)
    assert malformed.status_code == 422 and malformed.json()["error"] == "invalid_request"
    assert client.get("/api/v1/me").status_code == 200  # the entry cookie signs in too
    client.cookies.clear()
    assert client.get("/api/v1/me").status_code == 403  # no token
    assert client.get("/api/v1/me", headers={"Authorization": "Bearer nope"}).status_code == 403
    assert client.get("/api/v1/rounds/999", headers=headers).status_code == 404
    assert client.post("/api/v1/studies/nope/participants", json={}).status_code == 404


def test_illegal_and_malformed_moves_are_refused(client: TestClient) -> None:
    headers = _enter(client)
    board = _to_first_round(client, headers)["board"]
    url = f"/api/v1/rounds/{board['round_id']}/actions"
    sideways = client.post(url, headers=headers,
                           json={"seq": 1, "action": "move", "direction": "north"})
    assert sideways.status_code == 422
    cols, pos = board["cols"], board["position"]
    edge = "up" if pos < cols else ("left" if pos % cols == 0 else None)
    if edge is not None:
        off = client.post(url, headers=headers, json={"seq": 1, "action": "move",
                                                      "direction": edge})
        assert off.status_code == 422 and off.json()["error"] == "illegal_action"
    assert client.get(url.removesuffix("/actions"), headers=headers).json() == board


def test_the_demo_completes_with_decisions_in_worker_processes(settings: Settings) -> None:
    with TestClient(create_app(settings.model_copy(update={"planner_workers": 1}))) as client:
        done, _, _ = walk(client, "demo")
        assert done["kind"] == "complete"
        with sessions(client)() as session:
            steps = session.scalars(select(Step)).all()
            assert steps and all(s.fallback is None for s in steps)
            assert any(s.n_sims for s in steps)  # the planner condition searched
