"""The study database: one class per table (SQLAlchemy 2, typed ``Mapped`` columns).

Tables: studies (an exact config snapshot + its hash), participants, rounds, steps (one row per
turn, written in the transaction that advances the game), questionnaire_responses (one row per
item), events (page shown, reload, focus lost, resumed), page_visits (time on each page),
entry_keys (admin-issued pilot and bot links) and audit_log (hash-chained record of what
experimenters did).
Times are timezone-aware UTC.
The schema itself is built by the Alembic migrations in ``migrations/``, never ``create_all``.
"""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any, ClassVar

from sqlalchemy import (
    JSON,
    BigInteger,
    Boolean,
    DateTime,
    Float,
    ForeignKey,
    Index,
    Integer,
    MetaData,
    String,
    Text,
    UniqueConstraint,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship

NAMING_CONVENTION = {
    "ix": "ix_%(column_0_label)s",
    "uq": "uq_%(table_name)s_%(column_0_N_name)s",
    "ck": "ck_%(table_name)s_%(constraint_name)s",
    "fk": "fk_%(table_name)s_%(column_0_name)s_%(referred_table_name)s",
    "pk": "pk_%(table_name)s",
}


def utcnow() -> datetime:
    return datetime.now(UTC)


class Base(DeclarativeBase):
    metadata = MetaData(naming_convention=NAMING_CONVENTION)
    type_annotation_map: ClassVar[dict[Any, Any]] = {
        dict[str, Any]: JSON, list[Any]: JSON, datetime: DateTime(timezone=True)}


class Study(Base):
    """One version of a study design: a config edit makes a new row, so data always points
    at the exact design that produced it."""

    __tablename__ = "studies"
    __table_args__ = (UniqueConstraint("slug", "content_hash"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    slug: Mapped[str] = mapped_column(String(64), index=True)
    title: Mapped[str] = mapped_column(String(200))
    content_hash: Mapped[str] = mapped_column(String(64))
    config: Mapped[dict[str, Any]] = mapped_column(JSON)
    is_open: Mapped[bool] = mapped_column(Boolean, default=True)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)


class Participant(Base):
    __tablename__ = "participants"
    __table_args__ = (
        Index("ix_participants_study_status", "study_id", "status"),
        Index("ix_participants_external", "study_slug", "external_id"),
    )

    id: Mapped[int] = mapped_column(primary_key=True)
    public_id: Mapped[str] = mapped_column(String(32), unique=True)  # for exports and admins
    token_hash: Mapped[str] = mapped_column(String(64), unique=True)  # sha256 of the cookie
    code: Mapped[str] = mapped_column(String(16), unique=True)  # short, shown to the person
    study_id: Mapped[int] = mapped_column(ForeignKey("studies.id"))
    study_slug: Mapped[str] = mapped_column(String(64))
    external_id: Mapped[str | None] = mapped_column(String(128))
    recruitment: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    counterbalance_index: Mapped[int] = mapped_column(Integer)
    condition_order: Mapped[list[Any]] = mapped_column(JSON)
    map_order: Mapped[list[Any]] = mapped_column(JSON)
    plan: Mapped[list[Any]] = mapped_column(JSON)  # the flow's pages, fixed at entry
    page_index: Mapped[int] = mapped_column(Integer, default=0)
    status: Mapped[str] = mapped_column(String(20))
    is_bot: Mapped[bool] = mapped_column(Boolean, default=False)
    is_pilot: Mapped[bool] = mapped_column(Boolean, default=False)
    user_agent: Mapped[str | None] = mapped_column(String(400))
    # the browser window measured on the welcome page (size, pointer, touch), as checked
    device: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    # comprehension tries and wrong answers, attention-check failures (``flow`` keeps it)
    checks: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    consented_at: Mapped[datetime | None] = mapped_column()
    completed_at: Mapped[datetime | None] = mapped_column()
    ended_at: Mapped[datetime | None] = mapped_column()  # withdrawn, declined or timed out
    last_seen_at: Mapped[datetime] = mapped_column(default=utcnow)
    # an experimenter's decision: why this participant's data are left out (status excluded)
    excluded_reason: Mapped[str | None] = mapped_column(Text)
    excluded_at: Mapped[datetime | None] = mapped_column()
    excluded_by: Mapped[str | None] = mapped_column(String(64))
    # erased on request: personal fields blanked (and data deleted if asked); the row stays
    erased_at: Mapped[datetime | None] = mapped_column()
    # the pilot or bot link this participant came in with (None: an ordinary entry)
    entry_key_id: Mapped[int | None] = mapped_column(ForeignKey("entry_keys.id"))
    # page events stored and their bytes, counted as they are written: the caps
    # (STUDY_EVENT_MAX_*) cost one guarded update of this row, not a scan of the events
    event_count: Mapped[int] = mapped_column(Integer, default=0)
    event_bytes: Mapped[int] = mapped_column(Integer, default=0)

    study: Mapped[Study] = relationship()


class Round(Base):
    __tablename__ = "rounds"
    __table_args__ = (UniqueConstraint("participant_id", "index"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    participant_id: Mapped[int] = mapped_column(ForeignKey("participants.id"), index=True)
    index: Mapped[int] = mapped_column(Integer)  # 0.. in the order played
    kind: Mapped[str] = mapped_column(String(10))  # demo | practice | main
    main_index: Mapped[int | None] = mapped_column(Integer)  # 0.. among main rounds
    map_name: Mapped[str] = mapped_column(String(40))
    # the map as played, in the map-file format: a generated map exists nowhere else, and a
    # library map edited later still replays as it was (None: stored before it was kept)
    map_text: Mapped[str | None] = mapped_column(Text)
    map_source: Mapped[str | None] = mapped_column(String(12))  # shipped | private | generated
    map_seed: Mapped[int | None] = mapped_column(BigInteger)  # a generated map's seed
    condition_id: Mapped[str] = mapped_column(String(40))
    policy: Mapped[str] = mapped_column(String(30))
    style: Mapped[str | None] = mapped_column(String(30))
    policy_settings: Mapped[dict[str, Any]] = mapped_column(JSON)
    rules: Mapped[dict[str, Any]] = mapped_column(JSON)
    seed: Mapped[int] = mapped_column(Integer)
    status: Mapped[str] = mapped_column(String(10), default="playing")  # playing | finished
    # the live game, so any worker can continue it: the world state and the robot's memory
    world: Mapped[list[Any]] = mapped_column(JSON)
    policy_state: Mapped[dict[str, Any]] = mapped_column(JSON)
    last_seq: Mapped[int] = mapped_column(Integer, default=0)
    turns: Mapped[int] = mapped_column(Integer, default=0)
    score: Mapped[float | None] = mapped_column(Float)
    steps_used: Mapped[int] = mapped_column(Integer, default=0)
    falls: Mapped[int] = mapped_column(Integer, default=0)
    detections: Mapped[int] = mapped_column(Integer, default=0)
    interventions: Mapped[int] = mapped_column(Integer, default=0)
    reached_goal: Mapped[bool] = mapped_column(Boolean, default=False)
    started_at: Mapped[datetime] = mapped_column(default=utcnow)
    finished_at: Mapped[datetime | None] = mapped_column()


class Step(Base):
    """One turn: the human's proposal, the robot's answer, what happened."""

    __tablename__ = "steps"
    __table_args__ = (UniqueConstraint("round_id", "index"), UniqueConstraint("round_id", "seq"))

    id: Mapped[int] = mapped_column(primary_key=True)
    round_id: Mapped[int] = mapped_column(ForeignKey("rounds.id"), index=True)
    index: Mapped[int] = mapped_column(Integer)  # turn number in the round, from 0
    seq: Mapped[int] = mapped_column(Integer)  # the client's sequence number
    human_action: Mapped[str] = mapped_column(String(20))  # e.g. move_up, detect_left
    human_response: Mapped[str] = mapped_column(String(20))  # to the previous intervention
    robot_action: Mapped[str] = mapped_column(String(30))
    robot_direction: Mapped[str | None] = mapped_column(String(10))
    robot_message: Mapped[str | None] = mapped_column(Text)
    explanation: Mapped[str | None] = mapped_column(Text)
    pos_before: Mapped[int] = mapped_column(Integer)
    pos_after: Mapped[int] = mapped_column(Integer)
    fell: Mapped[bool] = mapped_column(Boolean)
    revealed: Mapped[list[Any]] = mapped_column(JSON)  # cells newly known after the turn
    reward: Mapped[float] = mapped_column(Float)
    reward_parts: Mapped[dict[str, Any]] = mapped_column(JSON)
    steps_after: Mapped[int] = mapped_column(Integer)
    done: Mapped[bool] = mapped_column(Boolean)
    received_at: Mapped[datetime] = mapped_column()
    decided_at: Mapped[datetime] = mapped_column()
    client_rt_ms: Mapped[float | None] = mapped_column(Float)
    decision_ms: Mapped[float] = mapped_column(Float)  # the robot's computation
    # what the participant waited: from the server receiving the move to sending the reply
    # (decision, queueing and any padding hold); None in rows written before it was kept
    response_ms: Mapped[float | None] = mapped_column(Float)
    n_sims: Mapped[int | None] = mapped_column(Integer)
    belief: Mapped[dict[str, Any] | None] = mapped_column(JSON)  # summary of the robot's belief
    decision_info: Mapped[dict[str, Any]] = mapped_column(JSON)
    fallback: Mapped[str | None] = mapped_column(String(200))  # why a fallback decided
    response: Mapped[dict[str, Any]] = mapped_column(JSON)  # what the client got (replays)


class QuestionnaireResponse(Base):
    __tablename__ = "questionnaire_responses"
    __table_args__ = (UniqueConstraint("participant_id", "instrument", "context", "item_id"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    participant_id: Mapped[int] = mapped_column(ForeignKey("participants.id"), index=True)
    instrument: Mapped[str] = mapped_column(String(40))
    context: Mapped[str] = mapped_column(String(20))  # pre_study | round_<n> | post_study
    round_index: Mapped[int | None] = mapped_column(Integer)
    item_id: Mapped[str] = mapped_column(String(60))
    value: Mapped[str] = mapped_column(Text)
    numeric: Mapped[float | None] = mapped_column(Float)
    scored: Mapped[float | None] = mapped_column(Float)  # reverse-keyed items reversed
    created_at: Mapped[datetime] = mapped_column(default=utcnow)


class Event(Base):
    __tablename__ = "events"

    id: Mapped[int] = mapped_column(primary_key=True)
    participant_id: Mapped[int] = mapped_column(ForeignKey("participants.id"), index=True)
    kind: Mapped[str] = mapped_column(String(30))
    page: Mapped[str | None] = mapped_column(String(60))
    detail: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    client_time: Mapped[datetime | None] = mapped_column()
    created_at: Mapped[datetime] = mapped_column(default=utcnow)


class PageVisit(Base):
    """The time a participant spent on one page of their plan: when the server first showed
    it and when they left it (server clock), and the browser's active time on it (visible and
    focused), summed over reloads."""

    __tablename__ = "page_visits"
    __table_args__ = (UniqueConstraint("participant_id", "page_index"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    participant_id: Mapped[int] = mapped_column(ForeignKey("participants.id"), index=True)
    page_index: Mapped[int] = mapped_column(Integer)  # 0.. in the participant's plan
    kind: Mapped[str] = mapped_column(String(20))  # consent, questionnaire, round, ...
    name: Mapped[str | None] = mapped_column(String(60))  # the instrument, round or transition
    entered_at: Mapped[datetime] = mapped_column(default=utcnow)
    left_at: Mapped[datetime | None] = mapped_column()
    active_ms: Mapped[float | None] = mapped_column(Float)
    hidden_ms: Mapped[float | None] = mapped_column(Float)
    shown_count: Mapped[int] = mapped_column(Integer, default=1)  # >1: reloaded or reopened


class AdminSession(Base):
    """A signed-in experimenter. Only the sha256 of the cookie is stored, so a leaked
    database cannot be replayed as a login."""

    __tablename__ = "admin_sessions"

    id: Mapped[int] = mapped_column(primary_key=True)
    token_hash: Mapped[str] = mapped_column(String(64), unique=True)
    username: Mapped[str] = mapped_column(String(64), index=True)
    csrf_token: Mapped[str] = mapped_column(String(64))
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    expires_at: Mapped[datetime] = mapped_column()
    last_seen_at: Mapped[datetime] = mapped_column(default=utcnow)


class LoginAttempt(Base):
    """One admin login try; the rate limit counts these so it holds across worker processes."""

    __tablename__ = "login_attempts"
    # the sign-in limits count per username and address, per address, and in all, since a time
    __table_args__ = (Index("ix_login_attempts_who_when", "username", "client_ip", "created_at"),
                      Index("ix_login_attempts_address_when", "client_ip", "created_at"),
                      Index("ix_login_attempts_when", "created_at"))

    id: Mapped[int] = mapped_column(primary_key=True)
    username: Mapped[str] = mapped_column(String(64))
    client_ip: Mapped[str] = mapped_column(String(64))
    succeeded: Mapped[bool] = mapped_column(Boolean)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)


class StudySetting(Base):
    """What an experimenter changed from the admin site; it outlives config edits (a new study
    version keeps the slug's recruitment state). No row: the config file's values apply."""

    __tablename__ = "study_settings"

    id: Mapped[int] = mapped_column(primary_key=True)
    slug: Mapped[str] = mapped_column(String(64), unique=True)
    is_open: Mapped[bool] = mapped_column(Boolean)
    is_pilot: Mapped[bool] = mapped_column(Boolean)
    target_per_cell: Mapped[int | None] = mapped_column(Integer)
    updated_at: Mapped[datetime] = mapped_column(default=utcnow)
    updated_by: Mapped[str] = mapped_column(String(64))


class EntryKey(Base):
    """An admin-issued link that marks whoever enters with it as a pilot or a bot (the only
    way to be one besides the study-wide pilot switch). Only the sha256 of the key is kept."""

    __tablename__ = "entry_keys"

    id: Mapped[int] = mapped_column(primary_key=True)
    study_slug: Mapped[str] = mapped_column(String(64), index=True)
    kind: Mapped[str] = mapped_column(String(10))  # pilot | bot
    token_hash: Mapped[str] = mapped_column(String(64), unique=True)
    label: Mapped[str | None] = mapped_column(String(120))
    created_by: Mapped[str] = mapped_column(String(64))
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    expires_at: Mapped[datetime | None] = mapped_column()
    max_uses: Mapped[int | None] = mapped_column(Integer)
    uses: Mapped[int] = mapped_column(Integer, default=0)
    revoked_at: Mapped[datetime | None] = mapped_column()


class MapSecret(Base):
    """A study's secret for generating its maps (``maps.generate``): the seeds of its maps
    derive from it, so nobody without the database can work out which maps it plays. Created
    on first use; never sent anywhere, never exported."""

    __tablename__ = "map_secrets"

    study_slug: Mapped[str] = mapped_column(String(64), primary_key=True)
    secret: Mapped[str] = mapped_column(String(64))
    created_at: Mapped[datetime] = mapped_column(default=utcnow)


class AuditEntry(Base):
    """One thing an experimenter (or the server) did, append-only. ``hash`` is the SHA-256 of
    the previous entry's hash and this entry's canonical JSON, so an edited, removed or
    reordered entry breaks the chain (``python -m backend check`` walks it)."""

    __tablename__ = "audit_log"

    id: Mapped[int] = mapped_column(primary_key=True)
    at: Mapped[datetime] = mapped_column(default=utcnow)
    actor: Mapped[str] = mapped_column(String(64))  # an admin username, or "server"
    action: Mapped[str] = mapped_column(String(40), index=True)
    study_slug: Mapped[str | None] = mapped_column(String(64), index=True)
    target: Mapped[str | None] = mapped_column(String(128))  # e.g. a participant's public id
    detail: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    # unique: two writers that read the same last entry cannot both append after it (a fork)
    prev_hash: Mapped[str] = mapped_column(String(64), unique=True)
    hash: Mapped[str] = mapped_column(String(64), unique=True)
