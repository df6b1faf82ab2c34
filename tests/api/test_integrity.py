"""Stored rounds replay exactly; concurrent copies of a move apply once; links, events and
withdrawal; a study file that changes under running participants."""

from __future__ import annotations

import threading
from typing import Any

from fastapi.testclient import TestClient
from sqlalchemy import func, select

from backend.api.app import create_app
from backend.db.models import Event, Participant, Round, Step, Study
from backend.domain import Game, RoundParams, WorldState, resolve_turn
from backend.settings import Settings
from backend.study.decisions.engine import DecisionRequest, compute_decision, grid_for, turn_seed
from backend.study.participation.replay import logged_human_action
from tests.api.test_flow import _enter, _move, _to_first_round, sessions
from tests.api.walker import walk


def test_every_stored_round_replays_from_its_seed_and_log(client: TestClient) -> None:
    walk(client, "demo")
    with sessions(client)() as session:
        rounds = session.scalars(select(Round)).all()
        assert rounds
        for round_ in rounds:
            game = Game(grid_for(round_.map_name), RoundParams(**round_.rules))
            state = game.initial_state()
            policy_state: dict[str, Any] = {}
            for step in session.scalars(select(Step).where(Step.round_id == round_.id)
                                        .order_by(Step.index)):
                human = int(logged_human_action(step.human_action))
                decision = compute_decision(DecisionRequest(
                    settings=round_.policy_settings, map_name=round_.map_name,
                    rules=round_.rules, world=tuple(state), human_action=human,
                    policy_state=policy_state, seed=turn_seed(round_.seed, step.index)))
                outcome = resolve_turn(game, state, human, decision.action)
                assert outcome.effective_robot_action.name.lower() == step.robot_action
                assert (outcome.pos_before, outcome.pos_after) == (step.pos_before,
                                                                   step.pos_after)
                state, policy_state = outcome.after, decision.policy_state
            assert state == WorldState(*round_.world)
            assert policy_state == round_.policy_state
            assert game.score(state) == round_.score


def test_two_copies_of_one_move_sent_at_once_apply_once(client: TestClient) -> None:
    headers = _enter(client)
    board = _to_first_round(client, headers)["board"]
    replies: list[Any] = []
    barrier = threading.Barrier(2)

    def send() -> None:
        barrier.wait()
        replies.append(_move(client, headers, board, 1))

    threads = [threading.Thread(target=send) for _ in range(2)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert [r.status_code for r in replies] == [200, 200], [r.text for r in replies]
    assert replies[0].json() == replies[1].json()
    with sessions(client)() as session:
        assert session.scalar(select(func.count()).select_from(Step)) == 1
        assert session.scalars(select(Round)).one().last_seq == 1


def test_the_entry_link_captures_recruitment_ids_and_the_resume_link_signs_in(
        client: TestClient) -> None:
    welcome = client.get("/study/demo?PROLIFIC_PID=abc&STUDY_ID=s&SESSION_ID=q&evil=1")
    assert welcome.status_code == 200 and "text/html" in welcome.headers["content-type"]
    reply = client.post("/study/demo/start", follow_redirects=False,
                        data={"PROLIFIC_PID": "abc", "STUDY_ID": "s", "SESSION_ID": "q",
                              "evil": "1"})
    assert reply.status_code == 303 and reply.headers["location"] == "/play"
    cookie = reply.cookies.get("study_session")
    assert cookie and "httponly" in reply.headers["set-cookie"].lower()
    with sessions(client)() as session:
        participant = session.scalars(select(Participant)).one()
        assert participant.recruitment == {"PROLIFIC_PID": "abc", "STUDY_ID": "s",
                                           "SESSION_ID": "q"}
        assert participant.external_id == "abc"
    client.cookies.clear()
    resumed = client.get(f"/resume/{cookie}", follow_redirects=False)
    assert resumed.status_code == 303 and resumed.headers["location"] == "/play"
    assert client.get("/api/v1/me").json()["kind"] == "consent"
    client.cookies.clear()
    too_long = client.post("/study/demo/start", data={"PROLIFIC_PID": "x" * 500},
                           follow_redirects=False)
    assert too_long.status_code == 422 and "printable" in too_long.text


def test_events_are_logged_and_withdrawal_ends_participation(client: TestClient) -> None:
    headers = _enter(client)
    ok = client.post("/api/v1/me/events", headers=headers,
                     json={"kind": "focus_lost", "page": "round", "detail": {"ms": 1200}})
    assert ok.status_code == 204
    bad = client.post("/api/v1/me/events", headers=headers, json={"kind": "hack"})
    assert bad.status_code == 422
    with sessions(client)() as session:
        assert [e.kind for e in session.scalars(select(Event))] == ["focus_lost"]
    assert client.post("/api/v1/me/withdraw", headers=headers).json() == {"status": "withdrawn"}
    assert client.post("/api/v1/me/withdraw", headers=headers).status_code == 409
    assert client.post("/api/v1/me/consent", json={"agree": True},
                       headers=headers).status_code == 409


def test_a_changed_study_file_does_not_disturb_running_participants(
        settings: Settings, tmp_path: Any) -> None:
    import shutil

    study_dir = tmp_path / "studies"
    shutil.copytree(settings.study_dir, study_dir)
    first_settings = settings.model_copy(update={"study_dir": study_dir})
    with TestClient(create_app(first_settings)) as first:
        headers = _enter(first)
        _to_first_round(first, headers)
    demo = study_dir / "demo.yaml"
    demo.write_text(demo.read_text().replace("estimated_minutes: 10", "estimated_minutes: 12"))
    with TestClient(create_app(first_settings)) as second:
        with second.app.state.study.sessions() as session:  # type: ignore[attr-defined]
            assert session.scalar(select(func.count()).select_from(Study)
                                  .where(Study.slug == "demo")) == 2
        page = second.get("/api/v1/me", headers=headers).json()
        assert page["kind"] == "round"
        reply = second.post(f"/api/v1/rounds/{page['board']['round_id']}/actions",
                            headers=headers, json={"seq": 1, "action": "move",
                                                   "direction": page["board"]["legal_actions"][0]
                                                   .removeprefix("move_")})
        assert reply.status_code == 200, reply.text
        _enter(second)
        with second.app.state.study.sessions() as session:  # type: ignore[attr-defined]
            ids = session.scalars(select(Participant.study_id).order_by(Participant.id)).all()
        assert ids[0] != ids[1]  # the newcomer gets the new version, the first keeps the old


def test_a_double_submitted_questionnaire_is_stored_once(client: TestClient) -> None:
    headers = _enter(client)
    page = client.post("/api/v1/me/consent", json={"agree": True}, headers=headers).json()
    instrument = page["instrument"]
    from tests.api.walker import valid_answers

    replies: list[Any] = []
    barrier = threading.Barrier(3)

    def submit() -> None:
        barrier.wait()
        replies.append(client.post(f"/api/v1/me/questionnaires/{instrument['id']}",
                                   json={"answers": valid_answers(instrument)},
                                   headers=headers))

    threads = [threading.Thread(target=submit) for _ in range(3)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert sorted(r.status_code for r in replies) == [200, 409, 409], [r.text for r in replies]
    with sessions(client)() as session:
        from backend.db.models import QuestionnaireResponse

        stored = session.scalars(select(QuestionnaireResponse)).all()
        assert len(stored) == len({a.item_id for a in stored}) > 0
    assert client.get("/api/v1/me", headers=headers).json()["kind"] == "instructions"
