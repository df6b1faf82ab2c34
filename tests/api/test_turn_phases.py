"""A turn is checked in one transaction and written in another, with the robot thinking in
between and no database connection held. What can happen in between must not corrupt the
round: a copy of the request that lands first, or the participant withdrawing."""

from __future__ import annotations

from typing import Any

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import func, select

from backend.db.models import Participant, Round, Step
from backend.study.decisions.engine import compute_decision
from backend.study.errors import Conflict
from backend.study.participation import flow, game
from tests.api.test_flow import _enter, _to_first_round, sessions
from tests.api.walker import greedy_move


def _pending(client: TestClient) -> tuple[game.PendingTurn, int, tuple[str, str]]:
    headers = _enter(client)
    board = _to_first_round(client, headers)["board"]
    action, direction = greedy_move(board)
    with sessions(client)() as session:
        round_ = session.get(Round, board["round_id"])
        assert round_ is not None
        participant_id = round_.participant_id
        participant = session.get(Participant, participant_id)
        pending = flow.begin_play(session, participant, round_.id, seq=1, action=action,
                                  direction=direction)
    assert isinstance(pending, game.PendingTurn)
    return pending, participant_id, (action, direction)


def _steps(client: TestClient, round_id: int) -> int:
    with sessions(client)() as session:
        return int(session.scalar(select(func.count()).select_from(Step)
                                  .where(Step.round_id == round_id)) or 0)


def test_a_copy_that_lands_first_is_the_answer_and_the_turn_applies_once(
        client: TestClient) -> None:
    first, _, (action, direction) = _pending(client)
    with sessions(client)() as session:  # the same request, checked again by a second copy
        participant = session.get(Participant, first.participant_id)
        second = flow.begin_play(session, participant, first.round_.id, seq=1,
                                 action=action, direction=direction)
    assert isinstance(second, game.PendingTurn)
    decision = compute_decision(first.request)
    replies: list[dict[str, Any]] = []
    for pending in (first, second):
        with sessions(client)() as session:
            replies.append(flow.finish_play(session, pending, decision, client_rt_ms=None))
            session.commit()
    assert replies[1] == replies[0]  # the loser answers with the stored reply
    assert _steps(client, first.round_.id) == 1
    with sessions(client)() as session:
        round_ = session.get(Round, first.round_.id)
        assert round_ is not None and round_.last_seq == 1 and round_.turns == 1


def test_a_participant_who_withdraws_while_the_robot_thinks_gets_nothing_written(
        client: TestClient) -> None:
    pending, participant_id, _ = _pending(client)
    with sessions(client)() as session:
        participant = session.get(Participant, participant_id)
        assert participant is not None
        flow.withdraw(participant)
        session.commit()
    decision = compute_decision(pending.request)
    with sessions(client)() as session, pytest.raises(Conflict) as refused:
        try:
            flow.finish_play(session, pending, decision, client_rt_ms=None)
        except Conflict:
            session.rollback()  # what the request's transaction does on any error
            raise
    assert refused.value.code == "participation_ended"
    assert _steps(client, pending.round_.id) == 0
    with sessions(client)() as session:
        round_ = session.get(Round, pending.round_.id)
        assert round_ is not None and round_.last_seq == 0 and round_.turns == 0
