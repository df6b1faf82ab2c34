"""Entry: a newcomer gets a place in the least-filled counterbalance cell, their pages and a
session token; a recruitment id seen before gets its own participation back."""

from __future__ import annotations

import random
import secrets
import zlib
from collections.abc import Mapping
from dataclasses import dataclass
from datetime import timedelta

from sqlalchemy.orm import Session

from backend.db import repo
from backend.db.models import Participant
from backend.study.definitions import StudyConfig
from backend.study.definitions.counterbalance import condition_orders, order_for
from backend.study.definitions.device import admit_device
from backend.study.definitions.plan import build_plan
from backend.study.definitions.study import map_order
from backend.study.errors import InvalidRequest, StudyBusy, StudyClosed
from backend.study.participation.common import ENDED, StudyContext, hash_token, touch
from backend.study.participation.common import now as _now
from backend.study.participation.recruitment import recruitment as admin_switches

CODE_ALPHABET = "ABCDEFGHJKLMNPQRSTUVWXYZ23456789"  # no 0/O or 1/I look-alikes
MAX_PARAM_LENGTH = 128


@dataclass(frozen=True)
class Entry:
    participant: Participant
    token: str
    resumed: bool = False  # an earlier participation given back (same recruitment id)


def enter(session: Session, ctx: StudyContext, params: Mapping[str, str], *,
          user_agent: str | None, is_bot: bool = False,
          capacity: int | None = None, device: Mapping[str, object] | None = None) -> Entry:
    """Create a participant in the least-filled counterbalance cell; returns it and its token.
    A recruitment id seen before (and repeats not allowed) gives that participation back.
    ``capacity`` (how many may play at once; None: no limit known) turns a newcomer beyond it
    away for now, as the study's ``capacity.when_full`` says. ``device`` (what the welcome
    page measured; None: nothing) is checked against the study's ``device:`` policy before
    anything is written, and stored with a new participant."""
    config = ctx.config
    # the experimenter's switches on the admin site win over the config file's open/pilot
    switches = admin_switches(session, config.slug, config_open=config.open,
                             config_pilot=config.pilot)
    if not switches.is_open:
        raise StudyClosed("this study is not accepting participants at the moment")
    measured = admit_device(config.device, device)  # the one device check, nothing written
    recruitment = _recruitment(config, params)
    external = (recruitment.get(config.recruitment.participant_id_param)
                if config.recruitment.participant_id_param else None)
    repo.lock_study(session, ctx.study_id)  # first write: assignments happen one at a time
    if external and not config.allow_repeat_participation:
        returning = repo.participant_by_external_id(session, config.slug, external)
        if returning is not None:
            return Entry(returning, resume_session(returning), resumed=True)
    if (config.max_participants is not None
            and repo.count_participants(session, config.slug) >= config.max_participants):
        raise StudyClosed("this study is full", code="study_full")
    _check_room(session, config, capacity)
    cells = condition_orders(config.counterbalance, [c.id for c in config.conditions])
    since = _now() - timedelta(minutes=config.active_cutoff_minutes)
    repo.time_out_idle(session, config.slug, since, _now())
    counts = repo.cell_counts(session, config.slug, since)
    cell = min(range(len(cells)), key=lambda i: (counts.get(i, 0), i))
    token = secrets.token_urlsafe(32)
    public_id = secrets.token_hex(16)
    rng = random.Random(zlib.crc32(public_id.encode()))
    order = list(order_for(config.counterbalance, cells, cell, rng))
    maps = list(map_order(config, rng))
    participant = Participant(
        public_id=public_id, token_hash=hash_token(token), code=_new_code(session),
        study_id=ctx.study_id, study_slug=config.slug, external_id=external,
        recruitment=recruitment, counterbalance_index=cell, condition_order=order,
        map_order=maps, plan=build_plan(config, order, maps, rng), page_index=0, status="started",
        is_bot=is_bot, is_pilot=switches.is_pilot, user_agent=(user_agent or "")[:400] or None,
        device=measured.model_dump() if measured is not None else None)
    session.add(participant)
    session.flush()
    return Entry(participant, token)


def resume_session(participant: Participant) -> str:
    """A returning participant (same recruitment id, another browser or lost cookies) gets
    their own participation back, at their current step (or their end page), under a fresh
    session token: the recruitment id is the key, and the older browser's session ends."""
    token = secrets.token_urlsafe(32)
    participant.token_hash = hash_token(token)
    if participant.status not in ENDED and participant.status != "completed":
        touch(participant)
    return token


BUSY_RETRY_S = 15


def _check_room(session: Session, config: StudyConfig, capacity: int | None) -> None:
    if capacity is None:
        return
    since = _now() - timedelta(seconds=config.capacity.active_window_s)
    if repo.count_playing(session, config.slug, since) < capacity:
        return
    if config.capacity.when_full == "refuse":
        raise StudyClosed("this study is full for now; please try again later",
                          code="study_full_for_now", detail={"capacity": capacity})
    raise StudyBusy("every place in this study is taken right now; you will be let in as "
                    "soon as one frees up", detail={"retry_after_s": BUSY_RETRY_S,
                                                    "capacity": capacity})


def _recruitment(config: StudyConfig, params: Mapping[str, str]) -> dict[str, str]:
    kept: dict[str, str] = {}
    for name in config.recruitment.params:
        value = params.get(name)
        if value is None or value == "":
            continue
        if len(value) > MAX_PARAM_LENGTH or not value.isprintable():
            raise InvalidRequest(f"recruitment parameter {name} is not a short printable text",
                                 detail={name: "at most 128 printable characters"})
        kept[name] = value
    return kept


def _new_code(session: Session) -> str:
    while True:
        code = "".join(secrets.choice(CODE_ALPHABET) for _ in range(8))
        if not repo.code_taken(session, code):
            return code
