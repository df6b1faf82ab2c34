"""The admin replay: every logged round replays frame by frame, agrees with its log, and
says so when the log has been tampered with."""

from __future__ import annotations

from collections.abc import Iterator
from itertools import pairwise
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import select

from backend.api.app import create_app
from backend.db.models import Round, Step
from backend.settings import Settings
from backend.study.decisions.engine import grid_for
from backend.study.errors import NotFound
from backend.study.participation.game import board
from backend.study.participation.replay import decisions_reproduced, replay_round
from tests.api.walker import walk


@pytest.fixture
def client(tmp_path: Path) -> Iterator[TestClient]:
    settings = Settings(database_url=f"sqlite:///{tmp_path / 'replay.db'}", planner_workers=0)
    with TestClient(create_app(settings)) as test_client:
        walk(test_client, "demo")
        yield test_client


def _sessions(client: TestClient) -> Any:
    return client.app.state.study.sessions  # type: ignore[attr-defined]


def test_every_round_replays_frame_by_frame_and_agrees_with_its_log(
        client: TestClient) -> None:
    with _sessions(client)() as session:
        rounds = session.scalars(select(Round)).all()
        assert len(rounds) >= 4
        for round_ in rounds:
            replay = replay_round(session, round_.id)
            steps = session.scalars(select(Step).where(Step.round_id == round_.id)).all()
            assert replay["consistent"], replay["mismatches"]
            assert len(replay["frames"]) == len(steps) + 1 == len(replay["steps"]) + 1
            last = replay["frames"][-1]["board"]
            live = board(round_)
            for key in ("position", "steps_used", "falls", "score", "believed_slippery",
                        "visited", "done"):
                assert last[key] == live[key], key
            truth = sorted(c for c in range(16) if grid_for(round_.map_name).is_slippery(c))
            assert all(sorted(f["true_slippery"]) == truth for f in replay["frames"])
            visited = [set(f["board"]["visited"]) for f in replay["frames"]]
            assert all(a <= b for a, b in pairwise(visited))
            positions = [f["board"]["position"] for f in replay["frames"][1:]]
            assert positions == [s.pos_after for s in sorted(steps, key=lambda s: s.index)]


def test_the_robot_decisions_are_reproduced_from_the_round_seed(client: TestClient) -> None:
    with _sessions(client)() as session:
        for round_ in session.scalars(select(Round)).all():
            steps = session.scalars(select(Step).where(Step.round_id == round_.id)
                                    .order_by(Step.index)).all()
            assert decisions_reproduced(round_, steps) == []


def test_a_tampered_log_is_reported_not_drawn_silently(client: TestClient) -> None:
    with _sessions(client)() as session:
        step = session.scalars(select(Step).order_by(Step.id)).first()
        assert step is not None
        step.pos_after = (step.pos_after + 1) % 16
        step.robot_action = ("interrupt" if step.robot_action == "no_assist" else "no_assist")
        session.flush()
        index = step.index
        replay = replay_round(session, step.round_id)
        session.rollback()
    assert not replay["consistent"]
    fields = {m["field"] for m in replay["mismatches"] if m["step_index"] == index}
    assert "pos_after" in fields


def test_an_unknown_round_is_not_found(client: TestClient) -> None:
    with _sessions(client)() as session, pytest.raises(NotFound):
        replay_round(session, 987654)
