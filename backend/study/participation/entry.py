"""Entry: a newcomer gets a place in the least-filled counterbalance cell, their pages and a
session token; a recruitment id seen before gets its own participation back."""

from __future__ import annotations

import random
import secrets
import zlib
from collections.abc import Mapping
from dataclasses import dataclass
from datetime import timedelta
from typing import Any

from sqlalchemy.orm import Session

from backend.db import repo
from backend.db.models import Participant
from backend.study.definitions import StudyConfig
from backend.study.definitions.counterbalance import condition_orders, order_for
from backend.study.definitions.device import admit_device
from backend.study.definitions.plan import build_plan
from backend.study.definitions.study import map_order
from backend.study.errors import InvalidRequest, StudyBusy, StudyClosed
from backend.study.participation import entry_keys, places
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
          user_agent: str | None, entry_key: str | None = None,
          capacity: int | None = None, device: Mapping[str, object] | None = None) -> Entry:
    """Create a participant in the least-filled counterbalance cell; returns it and its token.
    A recruitment id seen before (and repeats not allowed) gives that participation back.
    ``entry_key`` (a pilot or bot link an admin issued) marks the newcomer as one; an
    invalid key refuses the entry. ``capacity`` (how many may play at once; None: no limit
    known) turns a newcomer beyond it away for now, as the study's ``capacity.when_full``
    says. ``device`` (what the welcome page measured; None: nothing) is checked against the
    study's ``device:`` policy before anything is written, and stored with a new participant.
    The cell given here is provisional: it is settled at consent (``settle_place``)."""
    config = ctx.config
    # the experimenter's switches on the admin site win over the config file's open/pilot
    switches = admin_switches(session, config.slug, config_open=config.open,
                             config_pilot=config.pilot)
    if not switches.is_open:
        raise StudyClosed("this study is not accepting participants at the moment")
    measured = admit_device(config.device, device)  # the one device check, nothing written
    recruitment = _recruitment(config, params)
    id_param = config.recruitment.participant_id_param
    external = (normalise_id(recruitment[id_param], config.recruitment.id_case)
                if id_param and id_param in recruitment else None)
    if id_param and external is None and config.recruitment.require_participant_id \
            and not entry_key:
        raise InvalidRequest(
            f"this study link has no participant id (the {id_param} parameter); please open "
            "the study again from the recruitment site's link", code="participant_id_missing",
            detail={"param": id_param})
    repo.lock_study(session, ctx.study_id)  # first write: assignments happen one at a time
    now = _now()
    key = entry_keys.redeem(session, config.slug, entry_key, now) if entry_key else None
    if external and not config.allow_repeat_participation:
        returning = repo.participant_by_external_id(session, config.slug, external)
        if returning is not None:
            return Entry(returning, resume_session(returning), resumed=True)
    is_bot = key is not None and key.kind == "bot"
    is_pilot = not is_bot and (switches.is_pilot or key is not None)
    places.sweep(session, config, now)
    cells = condition_orders(config.counterbalance, [c.id for c in config.conditions])
    cell = places.choose_cell(session, config, len(cells), now, real=not (is_bot or is_pilot),
                              provisional=True)
    _check_room(session, config, capacity)
    token = secrets.token_urlsafe(32)
    public_id = secrets.token_hex(16)
    order, maps, plan = assignment(config, public_id, cell)
    participant = Participant(
        public_id=public_id, token_hash=hash_token(token), code=_new_code(session),
        study_id=ctx.study_id, study_slug=config.slug, external_id=external,
        recruitment=recruitment, counterbalance_index=cell, condition_order=order,
        map_order=maps, plan=plan, page_index=0, status="started", is_bot=is_bot,
        is_pilot=is_pilot, entry_key_id=key.id if key is not None else None,
        user_agent=(user_agent or "")[:400] or None,
        device=measured.model_dump() if measured is not None else None)
    session.add(participant)
    session.flush()
    return Entry(participant, token)


def assignment(config: StudyConfig, public_id: str,
               cell: int) -> tuple[list[str], list[str], list[Any]]:
    """A participant's condition order, maps and pages in ``cell``: drawn from a generator
    seeded by their public id, so the same cell always gives the same plan."""
    cells = condition_orders(config.counterbalance, [c.id for c in config.conditions])
    rng = random.Random(zlib.crc32(public_id.encode()))
    order = list(order_for(config.counterbalance, cells, cell, rng))
    maps = list(map_order(config, rng, owner=public_id))
    return order, maps, list(build_plan(config, order, maps, rng))


def settle_place(session: Session, ctx: StudyContext, participant: Participant) -> None:
    """At consent: take a place for good, in the least-filled cell with room now (the
    provisional cell may have filled while the consent form was read; then the plan is
    rebuilt for the new cell). ``StudyClosed`` (``study_full``) when no place is left; the
    participant stays on the consent page and nothing changes. Pilots and bots take none."""
    config = ctx.config
    if participant.is_bot or participant.is_pilot:
        return
    repo.lock_study(session, ctx.study_id)
    now = _now()
    cells = condition_orders(config.counterbalance, [c.id for c in config.conditions])
    try:
        cell = places.choose_cell(session, config, len(cells), now, exclude_id=participant.id)
    except StudyClosed as full:
        raise StudyClosed("every place in this study was taken while you were reading this "
                          "page, so you cannot take part; nothing you did here is kept as "
                          "study data. If you came from a recruitment site, please return "
                          "your submission there.", code=full.code) from None
    if cell != participant.counterbalance_index:
        order, maps, plan = assignment(config, participant.public_id, cell)
        participant.counterbalance_index, participant.condition_order = cell, order
        participant.map_order, participant.plan = maps, plan


def normalise_id(value: str, case: str) -> str:
    """A recruitment id as compared and stored: spaces around it trimmed, and lower case
    when the study compares ids case-insensitively (the original stays in ``recruitment``)."""
    value = value.strip()
    return value.lower() if case == "insensitive" else value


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
    """The study's recruitment parameters from a link's query: names matched without regard
    to case (``prolific_pid`` is ``PROLIFIC_PID``), values trimmed; empty ones are absent."""
    given: dict[str, set[str]] = {}
    for name, value in params.items():
        if value.strip():
            given.setdefault(name.lower(), set()).add(value.strip())
    kept: dict[str, str] = {}
    for name in config.recruitment.params:
        values = given.get(name.lower(), set())
        if len(values) > 1:
            raise InvalidRequest(f"recruitment parameter {name} is given more than once with "
                                 "different values", detail={name: "give it once"})
        if not values:
            continue
        value = values.pop()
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
