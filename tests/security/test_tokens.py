"""Participant ids and tokens are unguessable (>= 128 bits from ``secrets``), stored only as
hashes, and give access to nothing but their own rounds; production cannot run in debug
mode."""

from __future__ import annotations

import base64
import inspect
import string

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import select

from backend.api.app import create_app
from backend.db.models import Participant, Round
from backend.settings import Settings
from backend.study.participation import flow
from tests.api.admin_helpers import two_accounts
from tests.api.walker import greedy_move
from tests.security.crashes import crash_reply
from tests.security.participants import enter, to_first_round

SAMPLES = 40


def test_tokens_and_ids_come_from_secrets_with_at_least_128_bits() -> None:
    source = inspect.getsource(flow.enter)
    assert "secrets.token_urlsafe(32)" in source  # 256 bits
    assert "secrets.token_hex(16)" in source  # 128 bits


def test_issued_tokens_and_ids_are_long_distinct_and_stored_hashed(client: TestClient) -> None:
    tokens = [enter(client)[0] for _ in range(SAMPLES)]
    with client.app.state.study.sessions() as session:  # type: ignore[attr-defined]
        people = session.scalars(select(Participant)).all()
    ids = [p.public_id for p in people]
    assert len(set(tokens)) == len(set(ids)) == SAMPLES
    for token in tokens:
        raw = base64.urlsafe_b64decode(token + "=" * (-len(token) % 4))
        assert len(raw) * 8 >= 128, token
    for public_id in ids:
        assert len(public_id) * 4 >= 128 and set(public_id) <= set(string.hexdigits), public_id
    # no fixed prefix or counter: every position of the id varies across participants
    assert all(len({i[n] for i in ids}) > 1 for n in range(len(ids[0])))
    stored = {p.token_hash for p in people}
    assert not stored & set(tokens)
    assert stored == {flow.hash_token(t) for t in tokens}


def test_only_the_token_opens_a_session(client: TestClient) -> None:
    token, headers = enter(client)
    client.cookies.clear()
    with client.app.state.study.sessions() as session:  # type: ignore[attr-defined]
        person = session.scalars(select(Participant)).one()
    for guess in (person.public_id, person.code, flow.hash_token(token), token[:-1]):
        reply = client.get("/api/v1/me", headers={"Authorization": f"Bearer {guess}"})
        assert reply.status_code == 403 and reply.json()["error"] == "not_signed_in", guess
    assert client.get("/api/v1/me", headers=headers).status_code == 200


def test_another_participants_round_is_not_found(client: TestClient) -> None:
    _, alice = enter(client)
    _, bob = enter(client)
    client.cookies.clear()  # the Bearer headers alone say who is asking
    alice_board = to_first_round(client, alice)["board"]
    bob_board = to_first_round(client, bob)["board"]
    theirs = bob_board["round_id"]
    assert theirs != alice_board["round_id"]
    missing = client.get("/api/v1/rounds/987654", headers=alice)
    snooped = client.get(f"/api/v1/rounds/{theirs}", headers=alice)
    assert snooped.status_code == 404
    assert snooped.json() == missing.json()  # the same answer: no hint that it exists
    action, direction = greedy_move(bob_board)
    move = {"seq": 1, "action": action, "direction": direction}
    played = client.post(f"/api/v1/rounds/{theirs}/actions", headers=alice, json=move)
    assert played.status_code == 404
    with client.app.state.study.sessions() as session:  # type: ignore[attr-defined]
        assert session.get(Round, theirs).last_seq == 0  # type: ignore[union-attr]
    assert client.get(f"/api/v1/rounds/{theirs}", headers=bob).json() == bob_board
    assert client.get(f"/api/v1/rounds/{theirs}").status_code == 403  # nobody at all


def test_production_never_runs_in_debug_mode(monkeypatch: pytest.MonkeyPatch,
                                             settings: Settings) -> None:
    for name in ("STUDY_DEBUG", "DEBUG", "FASTAPI_DEBUG"):  # nothing in the environment
        monkeypatch.setenv(name, "true")
    production = settings.model_copy(update={"environment": "production",
                                             "cookie_secure": True,
                                             "admin_accounts": two_accounts()})
    app = create_app(production)
    assert app.debug is False
    crash_reply(app, "internals")
