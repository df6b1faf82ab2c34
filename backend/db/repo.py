"""Every query the application makes (the service layer never writes SQL itself)."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from datetime import datetime
from typing import Any

from sqlalchemy import CursorResult, delete, func, or_, select, update
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from backend.db.models import (
    Event,
    MapSecret,
    PageVisit,
    Participant,
    QuestionnaireResponse,
    Round,
    Step,
    Study,
)

ACTIVE_STATUSES = ("started", "consented", "playing", "post_study")


# --- studies ----------------------------------------------------------------------------
def get_or_create_study(session: Session, *, slug: str, title: str, content_hash: str,
                        config: dict[str, Any], is_open: bool) -> Study:
    study = session.scalars(select(Study).where(Study.slug == slug,
                                                Study.content_hash == content_hash)).first()
    if study is None:
        study = Study(slug=slug, title=title, content_hash=content_hash, config=config,
                      is_open=is_open)
        session.add(study)
        session.flush()
    return study


def lock_study(session: Session, study_id: int) -> None:
    """Serialise participant assignment for one study: a no-op write takes SQLite's write
    lock or PostgreSQL's row lock until the transaction ends."""
    session.execute(update(Study).where(Study.id == study_id).values(is_open=Study.is_open))


def held_places(session: Session, study_slug: str, *, holding: Sequence[str],
                active_since: datetime, exclude_id: int | None = None) -> dict[int, int]:
    """Places held per counterbalance cell: real participants (never pilots or bots) whose
    status holds a place; those still in the study count only if seen since
    ``active_since`` (an idle one is about to time out). ``holding`` lists the statuses that
    hold a place (consented onwards; ``excluded`` when exclusion keeps it)."""
    in_study = [s for s in holding if s in ACTIVE_STATUSES]
    finished = [s for s in holding if s not in ACTIVE_STATUSES]
    query = (select(Participant.counterbalance_index, func.count())
             .where(Participant.study_slug == study_slug, Participant.is_bot.is_(False),
                    Participant.is_pilot.is_(False),
                    or_(Participant.status.in_(finished),
                        Participant.status.in_(in_study)
                        & (Participant.last_seen_at >= active_since))))
    if exclude_id is not None:
        query = query.where(Participant.id != exclude_id)
    rows = session.execute(query.group_by(Participant.counterbalance_index))
    return {int(cell): int(n) for cell, n in rows}


def pilot_cells(session: Session, study_slug: str) -> dict[int, int]:
    """Pilots and bots per counterbalance cell (whatever their status): they are spread over
    the cells among themselves, so a pilot run tries every order."""
    rows = session.execute(
        select(Participant.counterbalance_index, func.count())
        .where(Participant.study_slug == study_slug,
               Participant.is_bot.is_(True) | Participant.is_pilot.is_(True))
        .group_by(Participant.counterbalance_index))
    return {int(cell): int(n) for cell, n in rows}


def time_out_idle(session: Session, study_slug: str, idle_since: datetime,
                  now: datetime) -> int:
    """Mark participants idle since before ``idle_since`` as timed out (their place is free)."""
    result = session.execute(update(Participant).where(
        Participant.study_slug == study_slug, Participant.status.in_(ACTIVE_STATUSES),
        Participant.last_seen_at < idle_since).values(status="timed_out", ended_at=now)
        .execution_options(synchronize_session=False))
    return int(getattr(result, "rowcount", 0) or 0)


def expire_unconsented(session: Session, study_slug: str, entered_before: datetime,
                       now: datetime) -> int:
    """End entries that never consented and came in before ``entered_before``."""
    result = session.execute(update(Participant).where(
        Participant.study_slug == study_slug, Participant.status == "started",
        Participant.created_at < entered_before).values(status="timed_out", ended_at=now)
        .execution_options(synchronize_session=False))
    return int(getattr(result, "rowcount", 0) or 0)


def count_playing(session: Session, study_slug: str, since: datetime) -> int:
    """Participants in the study now: started and not finished, seen since ``since``."""
    return int(session.scalar(select(func.count()).select_from(Participant).where(
        Participant.study_slug == study_slug, Participant.status.in_(ACTIVE_STATUSES),
        Participant.last_seen_at >= since)) or 0)


def participant_by_external_id(session: Session, study_slug: str,
                               external_id: str) -> Participant | None:
    """The study's earliest participant with this recruitment id (one per id unless repeats
    are allowed)."""
    return session.scalars(select(Participant).where(
        Participant.study_slug == study_slug, Participant.external_id == external_id)
        .order_by(Participant.id).limit(1)).first()


def external_id_taken(session: Session, study_slug: str, external_id: str) -> bool:
    return session.scalar(select(Participant.id).where(
        Participant.study_slug == study_slug, Participant.external_id == external_id)
        .limit(1)) is not None


# --- participants -------------------------------------------------------------------------
def participant_by_token_hash(session: Session, token_hash: str) -> Participant | None:
    return session.scalars(select(Participant).where(Participant.token_hash == token_hash)).first()


def participant_by_id(session: Session, participant_id: int) -> Participant | None:
    return session.get(Participant, participant_id)


def code_taken(session: Session, code: str) -> bool:
    return session.scalar(select(Participant.id).where(Participant.code == code)) is not None


def claim_page(session: Session, participant_id: int, *, expected: int, new: int) -> bool:
    """Move a participant on from page ``expected`` only if nobody else did (a double click
    or a duplicated request cannot submit one page twice)."""
    result = session.execute(update(Participant).where(
        Participant.id == participant_id, Participant.page_index == expected)
        .values(page_index=new).execution_options(synchronize_session=False))
    return bool(getattr(result, "rowcount", 0) == 1)


# --- rounds and steps ---------------------------------------------------------------------
def round_at(session: Session, participant_id: int, index: int) -> Round | None:
    return session.scalars(select(Round).where(Round.participant_id == participant_id,
                                               Round.index == index)).first()


def round_by_id(session: Session, round_id: int) -> Round | None:
    return session.get(Round, round_id)


def rounds_of(session: Session, participant_id: int) -> Sequence[Round]:
    return session.scalars(select(Round).where(Round.participant_id == participant_id)
                           .order_by(Round.index)).all()


def step_by_seq(session: Session, round_id: int, seq: int) -> Step | None:
    return session.scalars(select(Step).where(Step.round_id == round_id, Step.seq == seq)).first()


def steps_of(session: Session, round_id: int) -> Sequence[Step]:
    return session.scalars(select(Step).where(Step.round_id == round_id)
                           .order_by(Step.index)).all()


def advance_round(session: Session, round_id: int, *, expected_seq: int,
                  values: dict[str, Any]) -> bool:
    """Write a turn's new round state only if the round is still at ``expected_seq`` (nobody
    else applied this turn): the guard that makes every turn apply exactly once."""
    result = session.execute(update(Round).where(Round.id == round_id,
                                                 Round.last_seq == expected_seq)
                             .values(**values).execution_options(synchronize_session=False))
    return bool(getattr(result, "rowcount", 0) == 1)


def touch_if_active(session: Session, participant_id: int, now: datetime,
                    ended: Sequence[str]) -> bool:
    """Record the participant's activity unless their participation has ended (then False)."""
    result = session.execute(update(Participant).where(
        Participant.id == participant_id, Participant.status.not_in(ended))
        .values(last_seen_at=now).execution_options(synchronize_session=False))
    return bool(getattr(result, "rowcount", 0) == 1)


# --- questionnaires and events ------------------------------------------------------------
def answers_for(session: Session, participant_id: int, instrument: str,
                context: str) -> Sequence[QuestionnaireResponse]:
    return session.scalars(select(QuestionnaireResponse).where(
        QuestionnaireResponse.participant_id == participant_id,
        QuestionnaireResponse.instrument == instrument,
        QuestionnaireResponse.context == context)).all()


def add_answers(session: Session, rows: Iterable[QuestionnaireResponse]) -> None:
    session.add_all(list(rows))


def add_answers_once(session: Session, rows: Iterable[QuestionnaireResponse]) -> bool:
    """Insert answers unless the same ones (participant, instrument, context, item) are
    already stored: False then, and nothing of them is written."""
    savepoint = session.begin_nested()
    try:
        session.add_all(list(rows))
        session.flush()
    except IntegrityError:
        savepoint.rollback()
        return False
    savepoint.commit()
    return True


def add_event(session: Session, event: Event) -> None:
    session.add(event)


def claim_event_room(session: Session, participant_id: int, size: int, *, max_count: int,
                     max_bytes: int) -> bool:
    """Count one more event of ``size`` bytes against the participant's caps, unless either
    would be passed (then False, and nothing changes). One guarded update of the participant's
    row: of two concurrent events only one can take the last place."""
    result = session.execute(update(Participant).where(
        Participant.id == participant_id, Participant.event_count < max_count,
        Participant.event_bytes + size <= max_bytes)
        .values(event_count=Participant.event_count + 1,
                event_bytes=Participant.event_bytes + size)
        .execution_options(synchronize_session=False))
    return bool(getattr(result, "rowcount", 0) == 1)


def events_of(session: Session, participant_id: int) -> Sequence[Event]:
    return session.scalars(select(Event).where(Event.participant_id == participant_id)
                           .order_by(Event.id)).all()


# --- time on pages ---------------------------------------------------------------------------
def page_visit(session: Session, participant_id: int, page_index: int) -> PageVisit | None:
    return session.scalars(select(PageVisit).where(
        PageVisit.participant_id == participant_id, PageVisit.page_index == page_index)).first()


def visits_of(session: Session, participant_id: int) -> Sequence[PageVisit]:
    return session.scalars(select(PageVisit).where(PageVisit.participant_id == participant_id)
                           .order_by(PageVisit.page_index)).all()


def close_visit(session: Session, participant_id: int, page_index: int, at: datetime) -> None:
    """The participant left this page (first time only: a later look does not move it)."""
    session.execute(update(PageVisit).where(
        PageVisit.participant_id == participant_id, PageVisit.page_index == page_index,
        PageVisit.left_at.is_(None)).values(left_at=at)
        .execution_options(synchronize_session=False))


def add_visit_time(session: Session, participant_id: int, page_index: int, *,
                   active_ms: float, hidden_ms: float, shown: int) -> bool:
    """Add a browser's report (time since its last report) to a page's visit, in one
    statement, so that two reports arriving together both count."""
    result = session.execute(update(PageVisit).where(
        PageVisit.participant_id == participant_id, PageVisit.page_index == page_index)
        .values(active_ms=func.coalesce(PageVisit.active_ms, 0.0) + active_ms,
                hidden_ms=func.coalesce(PageVisit.hidden_ms, 0.0) + hidden_ms,
                shown_count=PageVisit.shown_count + shown)
        .execution_options(synchronize_session=False))
    return bool(getattr(result, "rowcount", 0) == 1)


def delete_participant_data(session: Session, participant_id: int) -> dict[str, int]:
    """Every answer, round, move and event of one participant (the participant's row stays,
    so the study still knows the place was taken); how many rows of each went."""
    rounds = select(Round.id).where(Round.participant_id == participant_id)
    statements = {
        "steps": delete(Step).where(Step.round_id.in_(rounds)),
        "rounds": delete(Round).where(Round.participant_id == participant_id),
        "answers": delete(QuestionnaireResponse).where(
            QuestionnaireResponse.participant_id == participant_id),
        "events": delete(Event).where(Event.participant_id == participant_id),
        "page_visits": delete(PageVisit).where(PageVisit.participant_id == participant_id),
    }
    counts = {}
    for name, statement in statements.items():  # steps before their rounds
        result = session.execute(statement)
        counts[name] = result.rowcount if isinstance(result, CursorResult) else 0
    return counts


def map_secret(session: Session, study_slug: str, new_secret: str) -> str:
    """The study's map secret, storing ``new_secret`` if it has none yet. Two first uses at
    once both end with the one that was stored first."""
    stored = session.get(MapSecret, study_slug)
    if stored is not None:
        return stored.secret
    savepoint = session.begin_nested()
    try:
        session.add(MapSecret(study_slug=study_slug, secret=new_secret))
        session.flush()
    except IntegrityError:
        savepoint.rollback()
        winner = session.get(MapSecret, study_slug, populate_existing=True)
        assert winner is not None  # the insert that beat this one
        return winner.secret
    savepoint.commit()
    return new_secret
