"""The read-only queries of the study data export, each streamed in batches.

Every query selects plain columns (no ORM objects, so nothing piles up in the session's
identity map) and runs with ``yield_per``: PostgreSQL then reads through a server-side cursor
and SQLite steps through the result, so memory stays flat however many rows a study has.
Rows come ordered by id. A study is its slug, all versions of it; bots and pilot participants
are left out unless asked for, in every table alike, so ids stay consistent across files.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import Any

from sqlalchemy import ColumnElement, Select, and_, case, false, func, select, true
from sqlalchemy.engine import Row
from sqlalchemy.orm import Session

from backend.db.models import (
    Event,
    PageVisit,
    Participant,
    QuestionnaireResponse,
    Round,
    Step,
    Study,
)

BATCH_ROWS = 500
RANKING_INSTRUMENT = "ranking"  # how flow.submit_ranking stores a ranking's rows

QR = QuestionnaireResponse


def begin_consistent_read(session: Session) -> None:
    """Make the export's queries see one snapshot of the database, so a participant who
    arrives halfway through cannot leave a round in rounds.csv without its participant.

    Only possible before the session's transaction starts: otherwise that transaction
    already decides what the queries see."""
    if session.in_transaction():
        return
    dialect = session.get_bind().dialect.name
    if dialect == "postgresql":
        session.connection(execution_options={"isolation_level": "REPEATABLE READ",
                                              "postgresql_readonly": True})
    elif dialect == "sqlite":
        # pysqlite opens transactions only before writes; an explicit BEGIN keeps one read
        # snapshot (WAL) from the first SELECT until the session ends
        session.connection().exec_driver_sql("BEGIN")


def study_versions(session: Session, slug: str) -> Sequence[Row[Any]]:
    """Every recorded version of a study (a handful of rows), oldest first."""
    return session.execute(
        select(Study.id, Study.slug, Study.title, Study.content_hash, Study.config,
               Study.created_at)
        .where(Study.slug == slug).order_by(Study.id)).all()


def _stream(session: Session, statement: Select[Any]) -> Iterator[Row[Any]]:
    result = session.execute(statement.execution_options(yield_per=BATCH_ROWS))
    try:
        yield from result
    finally:
        result.close()  # frees the server-side cursor if the reader stops early


def _in_export(slug: str, include_bots: bool, include_pilots: bool
               ) -> list[ColumnElement[bool]]:
    conditions: list[ColumnElement[bool]] = [Participant.study_slug == slug]
    if not include_bots:
        conditions.append(Participant.is_bot == false())
    if not include_pilots:
        conditions.append(Participant.is_pilot == false())
    return conditions


def participant_rows(session: Session, slug: str, *, include_bots: bool,
                     include_pilots: bool) -> Iterator[Row[Any]]:
    return _stream(session, select(
        Participant.id, Participant.public_id, Participant.study_slug, Participant.study_id,
        Study.content_hash, Participant.status, Participant.is_bot, Participant.is_pilot,
        Participant.counterbalance_index, Participant.condition_order, Participant.map_order,
        Participant.external_id, Participant.recruitment, Participant.created_at,
        Participant.consented_at, Participant.completed_at, Participant.ended_at,
        Participant.last_seen_at, Participant.user_agent, Participant.checks,
        Participant.device, Participant.plan, Participant.excluded_reason,
        Participant.excluded_at, Participant.excluded_by, Participant.erased_at)
        .join(Study, Participant.study_id == Study.id)
        .where(*_in_export(slug, include_bots, include_pilots))
        .order_by(Participant.id))


def round_rows(session: Session, slug: str, *, include_bots: bool, include_pilots: bool,
               by_participant: bool = False) -> Iterator[Row[Any]]:
    """Rounds by id, or grouped by participant (``by_participant``, for the wide file)."""
    order = (Round.participant_id, Round.index) if by_participant else (Round.id,)
    # turns a safe fallback answered instead of the condition's robot (a worker timed out,
    # died, or every worker was busy): a round with many is not the manipulation it claims
    fallbacks = (select(func.count()).select_from(Step)
                 .where(Step.round_id == Round.id, Step.fallback.is_not(None))
                 .correlate(Round).scalar_subquery().label("fallbacks"))
    return _stream(session, select(
        Round.id, Round.participant_id, Participant.public_id, Participant.study_id,
        Round.index.label("round_index"), Round.kind,
        Round.main_index, Round.condition_id, Round.policy, Round.style, Round.map_name,
        Round.map_text, Round.map_source, Round.map_seed, Round.seed, Round.status,
        Round.reached_goal, Round.steps_used, Round.falls,
        Round.detections, Round.interventions, Round.score, Round.started_at,
        Round.finished_at, fallbacks)
        .join(Participant, Round.participant_id == Participant.id)
        .where(*_in_export(slug, include_bots, include_pilots))
        .order_by(*order))


def step_rows(session: Session, slug: str, *, include_bots: bool,
              include_pilots: bool) -> Iterator[Row[Any]]:
    """Steps round by round, in turn order, with the reply each one sent (its board is what
    the participant saw before the next turn) and the round's map and rules."""
    return _stream(session, select(
        Step.id, Step.round_id, Participant.public_id, Step.index.label("step_index"),
        Step.seq, Step.human_action, Step.human_response, Step.robot_action,
        Step.robot_direction, Step.robot_message, Step.explanation, Step.pos_before,
        Step.pos_after, Step.fell, Step.reward, Step.steps_after, Step.done, Step.received_at,
        Step.decided_at, Step.client_rt_ms, Step.decision_ms, Step.response_ms, Step.n_sims,
        Step.fallback, Step.belief, Step.response, Round.map_name, Round.map_text,
        Round.rules)
        .join(Round, Step.round_id == Round.id)
        .join(Participant, Round.participant_id == Participant.id)
        .where(*_in_export(slug, include_bots, include_pilots))
        .order_by(Step.round_id, Step.index, Step.id))


def answer_rows(session: Session, slug: str, *, include_bots: bool, include_pilots: bool,
                by_participant: bool = False) -> Iterator[Row[Any]]:
    """Questionnaire answers (not rankings), with the condition of the round they follow.
    ``by_participant`` orders them by participant first, so one participant's answers come
    together (for scoring)."""
    order = (QR.participant_id, QR.id) if by_participant else (QR.id,)
    return _stream(session, select(
        QR.id, QR.participant_id, Participant.public_id, QR.instrument, QR.context,
        QR.round_index, Round.condition_id, Round.kind.label("round_kind"), QR.item_id,
        QR.value, QR.numeric, QR.scored, QR.created_at)
        .join(Participant, QR.participant_id == Participant.id)
        .outerjoin(Round, and_(Round.participant_id == QR.participant_id,
                               Round.index == QR.round_index))
        .where(QR.instrument != RANKING_INSTRUMENT,
               *_in_export(slug, include_bots, include_pilots))
        .order_by(*order))


def ranking_rows(session: Session, slug: str, *, include_bots: bool,
                 include_pilots: bool) -> Iterator[Row[Any]]:
    return _stream(session, select(
        QR.participant_id, Participant.public_id, Participant.study_id, QR.item_id, QR.numeric,
        func.count().over(partition_by=QR.participant_id).label("n_conditions"))
        .join(Participant, QR.participant_id == Participant.id)
        .where(QR.instrument == RANKING_INSTRUMENT,
               *_in_export(slug, include_bots, include_pilots))
        .order_by(QR.participant_id, QR.numeric, QR.id))


def event_rows(session: Session, slug: str, *, include_bots: bool,
               include_pilots: bool) -> Iterator[Row[Any]]:
    return _stream(session, select(
        Event.id, Participant.public_id, Event.kind, Event.page, Event.detail,
        Event.client_time, Event.created_at)
        .join(Participant, Event.participant_id == Participant.id)
        .where(*_in_export(slug, include_bots, include_pilots))
        .order_by(Event.id))


def page_visit_rows(session: Session, slug: str, *, include_bots: bool,
                    include_pilots: bool) -> Iterator[Row[Any]]:
    return _stream(session, select(
        Participant.public_id, PageVisit.page_index, PageVisit.kind, PageVisit.name,
        PageVisit.entered_at, PageVisit.left_at, PageVisit.active_ms, PageVisit.hidden_ms,
        PageVisit.shown_count)
        .join(Participant, PageVisit.participant_id == Participant.id)
        .where(*_in_export(slug, include_bots, include_pilots))
        .order_by(PageVisit.participant_id, PageVisit.page_index))


def participants_per_version(session: Session, slug: str, *, include_bots: bool,
                             include_pilots: bool) -> dict[int, int]:
    """Study version id -> how many of the export's participants entered it."""
    rows = session.execute(
        select(Participant.study_id, func.count())
        .where(*_in_export(slug, include_bots, include_pilots))
        .group_by(Participant.study_id))
    return {int(study_id): int(n) for study_id, n in rows}


def bonus_rows(session: Session, slug: str) -> Iterator[Row[Any]]:
    """Participants a performance bonus may be paid to (completed; never bots, pilots or
    erased participants), with their finished main rounds' total score, count and goals."""
    main = and_(Round.participant_id == Participant.id, Round.kind == "main",
                Round.status == "finished")
    return _stream(session, select(
        Participant.id, Participant.public_id, Participant.external_id, Participant.study_id,
        func.coalesce(func.sum(Round.score), 0.0).label("score_total"),
        func.count(Round.id).label("main_rounds"),
        func.coalesce(func.sum(case((Round.reached_goal == true(), 1), else_=0)), 0)
        .label("goals"))
        .outerjoin(Round, main)
        .where(Participant.study_slug == slug, Participant.status == "completed",
               Participant.is_bot == false(), Participant.is_pilot == false(),
               Participant.erased_at.is_(None))
        .group_by(Participant.id, Participant.public_id, Participant.external_id,
                  Participant.study_id)
        .order_by(Participant.id))
