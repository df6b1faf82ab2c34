"""The check every end-to-end test makes of the rounds it stored: each replays from its seed."""

from __future__ import annotations

from collections.abc import Iterable

from sqlalchemy.orm import Session

from backend.db import repo
from backend.db.models import Round
from backend.study.participation.replay import decisions_reproduced, replay_round


def assert_rounds_replay(session: Session, rounds: Iterable[Round]) -> None:
    """Every round's stored state equals a replay of its logged actions, and every robot
    decision is reproduced from the round's seed."""
    for round_ in rounds:
        replay = replay_round(session, round_.id)
        assert replay["consistent"], (round_.id, replay["mismatches"])
        steps = list(repo.steps_of(session, round_.id))
        assert decisions_reproduced(round_, steps) == [], round_.id
