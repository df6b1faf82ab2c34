"""The participant flow: one page at a time (entry and assignment are ``entry.py``).

Every action names the page it belongs to; an action for any other page is refused with a
``Conflict`` that carries the current page, so a stale tab or a bot can always find its way
back. Status ladder: started -> consented -> playing -> post_study -> completed, or declined,
withdrawn, screened_out / failed_checks (``checking.py``), or timed_out: a participant idle
for longer than the study's ``active_cutoff_minutes`` is marked timed out when the next
participant arrives, which frees their counterbalance cell; their participation has ended
(as on Prolific). Each page's time is kept by ``visits.py``.
"""

from __future__ import annotations

import json
import zlib
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from datetime import datetime
from typing import Any

from sqlalchemy.orm import Session

from backend.db import repo
from backend.db.models import Event, Participant, QuestionnaireResponse, Round
from backend.study.decisions.engine import DecisionResult
from backend.study.definitions.instruments import (
    ranking_keys,
    validate_answers,
    validate_ranking,
)
from backend.study.definitions.plan import Page, progress
from backend.study.errors import Conflict, InvalidRequest, LimitReached, NotFound, TooLarge
from backend.study.participation import checking, game, visits
from backend.study.participation.common import ENDED, StudyContext, hash_token, touch
from backend.study.participation.common import now as _now
from backend.study.participation.entry import Entry, enter, resume_session, settle_place
from backend.study.participation.maps import round_map

__all__ = ["ENDED", "Entry", "StudyContext", "enter", "hash_token", "resume_session", "touch"]

EVENT_KINDS = ("page_shown", "reload", "focus_lost", "focus_gained", "resumed", "visibility",
               "page_time")


# --- where the participant is ----------------------------------------------------------------
def current_page(participant: Participant) -> Page:
    plan = participant.plan
    return dict(plan[min(participant.page_index, len(plan) - 1)])


def _check_active(participant: Participant) -> None:
    if participant.status in ENDED:
        raise Conflict("this participation has ended", code="participation_ended",
                       detail={"status": participant.status})


def expect(participant: Participant, kind: str) -> Page:
    _check_active(participant)
    page = current_page(participant)
    if page["kind"] != kind:
        raise Conflict(f"this is not the current step (the current step is {page['kind']})",
                       code="wrong_page", detail={"current": page["kind"]})
    return page


def page_payload(session: Session, ctx: StudyContext,
                 participant: Participant) -> dict[str, Any]:
    """The current page with what it needs to be shown (and nothing the participant may not
    see). Arriving at a round page starts that round."""
    page = current_page(participant)
    kind = page["kind"]
    body: dict[str, Any] = {"kind": kind, "status": participant.status,
                            "progress": progress(participant.plan, participant.page_index),
                            "participant_code": participant.code}
    if participant.status not in ENDED:
        visits.shown(session, participant)
    config = ctx.config
    if kind == "consent":
        body["consent_text"] = config.consent.text
        body["title"] = config.title
    elif kind == "questionnaire":
        body["instrument"] = checking.public_instrument(checking.shown_instrument(ctx, page))
        body["context"] = page["context"]
        body["robot"] = _robot_of_round(ctx, participant, page.get("round_index"))
    elif kind == "comprehension":
        body.update(checking.comprehension_page(ctx, participant, page))
    elif kind == "round":
        round_ = start_round(session, ctx, participant, page)
        body["round_kind"] = page["round_kind"]
        body["condition_label"] = config.condition(page["condition"]).label
        body["robot"] = _robot(ctx, page["condition"])
        body["board"] = game.board(round_)
    elif kind == "transition":
        body.update(title=page["title"], paragraphs=page["paragraphs"],
                    robot=_robot(ctx, page["robot"]) if page.get("robot") else None)
    elif kind == "debrief" and config.debrief is not None:
        body.update(title=config.debrief.title, text=config.debrief.text)
    elif kind == "ranking":  # opaque keys: a condition id would name the adversarial robot
        keys = ranking_keys(participant.public_id, page["conditions"])
        body["conditions"] = [{"key": key, **_robot(ctx, c)} for key, c in keys.items()]
    elif kind == "complete":
        body.update(completion(ctx, participant))
    return body


def _robot(ctx: StudyContext, condition_id: str) -> dict[str, Any]:
    """How a participant knows a robot: its label and colour (never its policy)."""
    condition = ctx.config.condition(condition_id)
    return {"label": condition.label, "colour": condition.colour}


def _robot_of_round(ctx: StudyContext, participant: Participant,
                    round_index: int | None) -> dict[str, Any] | None:
    """The robot a post-round questionnaire asks about: the one of the round just played."""
    if round_index is None:
        return None
    for page in participant.plan:
        if page["kind"] == "round" and page["round_index"] == round_index:
            return _robot(ctx, page["condition"])
    return None


def completion(ctx: StudyContext, participant: Participant) -> dict[str, Any]:
    completed = ctx.config.completion
    return {"completion_code": completed.code,
            "redirect_url": completed.redirect_for(participant.code, participant.external_id)}


# --- rounds --------------------------------------------------------------------------------
def start_round(session: Session, ctx: StudyContext, participant: Participant,
                page: Page) -> Round:
    existing = repo.round_at(session, participant.id, page["round_index"])
    if existing is not None:
        return existing
    condition = ctx.config.condition(page["condition"])
    rules = asdict(ctx.config.round_params())
    played = round_map(session, ctx.config, public_id=participant.public_id,
                       map_name=page["map"], round_kind=page["round_kind"])
    round_ = Round(
        participant_id=participant.id, index=page["round_index"], kind=page["round_kind"],
        main_index=page["main_index"], map_name=played.name, map_text=played.text,
        map_source=played.source, map_seed=played.seed, condition_id=condition.id,
        policy=condition.policy, style=condition.style,
        policy_settings=condition.model_dump(mode="json"), rules=rules,
        seed=zlib.crc32(f"{participant.public_id}:{page['round_index']}".encode()) & 0x7FFFFFFF,
        world=game.initial_world(played.grid, rules), policy_state={})
    session.add(round_)
    session.flush()
    if participant.status in ("started", "consented"):
        participant.status = "playing"
    return round_


def round_for_participant(session: Session, participant: Participant, round_id: int) -> Round:
    round_ = repo.round_by_id(session, round_id)
    if round_ is None or round_.participant_id != participant.id:
        raise NotFound("no such round for this participant")
    return round_


def begin_play(session: Session, participant: Participant, round_id: int, *, seq: int,
               action: str, direction: str) -> game.PendingTurn | dict[str, Any]:
    """Check a proposal (reads only): the pending turn for the robot, or the stored reply to a
    repeated request (answered even after the round ended)."""
    _check_active(participant)
    round_ = round_for_participant(session, participant, round_id)
    page = current_page(participant)
    repeat = seq == round_.last_seq
    if not repeat and (page["kind"] != "round" or page["round_index"] != round_.index):
        raise Conflict("this round is not the current step", code="wrong_page",
                       detail={"current": page["kind"]})
    pending = game.begin_turn(round_, seq=seq, action=action, direction=direction)
    if isinstance(pending, game.PendingTurn):
        return pending
    return game.stored_reply(session, round_.id, pending)


def finish_play(session: Session, pending: game.PendingTurn, decision: DecisionResult, *,
                client_rt_ms: float | None) -> dict[str, Any]:
    """Write the turn the robot has answered for the participant ``begin_play`` checked; one
    who withdrew or timed out meanwhile is refused, and nothing is written."""
    reply = game.finish_turn(session, pending, decision, client_rt_ms=client_rt_ms)
    if not repo.touch_if_active(session, pending.participant_id, _now(), ENDED):
        raise Conflict("this participation has ended", code="participation_ended")  # rolls back
    return reply


# --- page actions ---------------------------------------------------------------------------
def _advance(session: Session, participant: Participant) -> None:
    """Go to the next page; the guarded update makes a duplicate submission a conflict, and it
    runs before anything else is written."""
    new = min(participant.page_index + 1, len(participant.plan) - 1)
    if not repo.claim_page(session, participant.id, expected=participant.page_index, new=new):
        raise Conflict("this step was already submitted", code="wrong_page",
                       detail={"current": "changed"})
    visits.left(session, participant, participant.page_index)
    participant.page_index = new
    kind = current_page(participant)["kind"]
    if kind == "ranking":
        participant.status = "post_study"
    elif kind == "complete" and participant.status != "completed":
        participant.status = "completed"
        participant.completed_at = _now()


def consent(session: Session, ctx: StudyContext, participant: Participant,
            agree: bool) -> None:
    """Agreeing takes a place for good (``entry.settle_place``: ``study_full`` if none is
    left, and nothing changes); declining keeps nothing but the recruitment id."""
    expect(participant, "consent")
    touch(participant)
    if not agree:  # nothing else is kept: the external id stays only to refuse a second entry
        participant.status = "declined"
        participant.recruitment = {}
        participant.user_agent = participant.device = None
        participant.ended_at = _now()
        repo.delete_participant_data(session, participant.id)  # its time on the consent page
        return
    settle_place(session, ctx, participant)
    _advance(session, participant)
    participant.status = "consented"
    participant.consented_at = _now()


def submit_questionnaire(session: Session, ctx: StudyContext, participant: Participant,
                         instrument_id: str, answers: Mapping[str, Any]) -> None:
    page = expect(participant, "questionnaire")
    if page["instrument"] != instrument_id:
        raise Conflict(f"the current questionnaire is {page['instrument']}", code="wrong_page",
                       detail={"current": "questionnaire", "instrument": page["instrument"]})
    valid = validate_answers(checking.shown_instrument(ctx, page), answers)
    touch(participant)
    _advance(session, participant)
    repo.add_answers(session, (
        QuestionnaireResponse(participant_id=participant.id, instrument=instrument_id,
                              context=page["context"], round_index=page["round_index"],
                              item_id=item, value=answer.raw, numeric=answer.numeric,
                              scored=answer.scored)
        for item, answer in valid.items()))
    ending = checking.attention_outcome(ctx, participant, page, valid)
    if ending is not None:
        _end(session, participant, ending)


def submit_comprehension(session: Session, ctx: StudyContext, participant: Participant,
                         answers: Mapping[str, Any]) -> dict[str, Any]:
    """Grade one try of the comprehension check: go on when every answer is right, else
    show the questions again (with the instructions they are about) until the tries are used
    up, then the study's ``comprehension.on_fail``. Returns the try's result."""
    page = expect(participant, "comprehension")
    instrument = ctx.instruments[page["instrument"]]
    valid = validate_answers(instrument, answers)
    attempt, wrong, then = checking.grade_comprehension(ctx, participant, instrument, valid)
    touch(participant)
    # a try's answers are unique (participant, instrument, attempt_<n>, item): a duplicated
    # submission of the same try fails here, before anything else is written
    if not repo.add_answers_once(session, (
            QuestionnaireResponse(participant_id=participant.id, instrument=instrument.id,
                                  context=f"attempt_{attempt}", round_index=None,
                                  item_id=item, value=answer.raw, numeric=None,
                                  scored=0.0 if item in wrong else 1.0)
            for item, answer in valid.items())):
        raise Conflict("this try was already submitted", code="wrong_page",
                       detail={"current": "changed"})
    if then == "advance":
        _advance(session, participant)
    elif then != "retry":
        _end(session, participant, then)
    return {"attempt": attempt, "passed": not wrong, "wrong": wrong, "next": then}


def _end(session: Session, participant: Participant, status: str) -> None:
    """End the participation early with ``status`` (an ``ENDED`` status: screened out,
    failed the checks)."""
    participant.status = status
    participant.ended_at = _now()
    visits.left(session, participant, participant.page_index)


def continue_(session: Session, participant: Participant) -> None:
    """Leave the instructions, a transition or debriefing page, or a round whose summary the
    participant has seen."""
    _check_active(participant)
    page = current_page(participant)
    if page["kind"] in ("instructions", "transition", "debrief"):
        expect(participant, page["kind"])
    elif page["kind"] == "round":
        expect(participant, "round")
        round_ = repo.round_at(session, participant.id, page["round_index"])
        if round_ is None or round_.status != "finished":
            raise Conflict("the round is not finished yet", code="round_not_finished")
    else:
        raise Conflict(f"the current step ({page['kind']}) needs its own answer",
                       code="wrong_page", detail={"current": page["kind"]})
    touch(participant)
    _advance(session, participant)


def submit_ranking(session: Session, participant: Participant, ranking: list[str], *,
                   confirm_unchanged: bool = False) -> None:
    """Store a ranking of the page's robot keys, as the condition ids they stand for. The
    order the page started in (the participant's own random order) is accepted only with
    ``confirm_unchanged``: the page asks first, so that an untouched list is a choice and not
    the order it happened to start in."""
    page = expect(participant, "ranking")
    ordered = validate_ranking(ranking, ranking_keys(participant.public_id, page["conditions"]))
    if ordered == list(page["conditions"]) and not confirm_unchanged:
        raise Conflict("the ranking is in the order it started in; confirm that this is your "
                       "ranking", code="ranking_unchanged")
    touch(participant)
    _advance(session, participant)
    repo.add_answers(session, (
        QuestionnaireResponse(participant_id=participant.id, instrument="ranking",
                              context="post_study", round_index=None, item_id=condition,
                              value=str(rank), numeric=float(rank), scored=float(rank))
        for rank, condition in enumerate(ordered, start=1)))


def withdraw(participant: Participant, session: Session | None = None, *,
             delete_data: bool = False) -> dict[str, int]:
    """End the participation at the participant's request. ``delete_data`` also removes
    every answer, move and event and the recruitment parameters and browser kept with them;
    the recruitment id stays, so that the person is recognised (not given a new place) and
    the recruitment platform can be told. Returns what was deleted."""
    if participant.status == "completed" or participant.status in ENDED:
        raise Conflict("this participation has already ended", code="participation_ended")
    participant.status = "withdrawn"
    participant.ended_at = _now()
    if session is not None:
        visits.left(session, participant, participant.page_index)
    if not delete_data:
        return {}
    if session is None:
        raise ValueError("deleting a participant's data needs the session")
    deleted = repo.delete_participant_data(session, participant.id)
    participant.recruitment, participant.user_agent, participant.device = {}, None, None
    participant.checks = {}
    return deleted


@dataclass(frozen=True)
class EventLimits:
    """Caps on a participant's page events (``STUDY_EVENT_MAX_*``): how many are kept, their
    bytes together, and the bytes of one. A real session logs a few hundred small events."""

    max_count: int = 2000
    max_total_bytes: int = 1_000_000
    max_event_bytes: int = 4096


def event_size(kind: str, page: str | None, detail: Mapping[str, Any]) -> int:
    """An event's bytes as stored: its kind, its page and its detail's JSON text."""
    return len(kind.encode()) + len((page or "").encode()) + len(
        json.dumps(dict(detail), default=str).encode())


def log_event(session: Session, participant: Participant, kind: str, page: str | None,
              detail: Mapping[str, Any], client_time: datetime | None, *,
              limits: EventLimits = EventLimits()) -> None:
    """Store a page event: ``TooLarge`` for one over ``limits.max_event_bytes``,
    ``LimitReached`` once the participant's count or bytes are used up; either way nothing is
    stored and the rest of the study is untouched."""
    if kind not in EVENT_KINDS:
        raise InvalidRequest(f"event kind must be one of {', '.join(EVENT_KINDS)}")
    size = event_size(kind, page, detail)
    if size > limits.max_event_bytes:
        raise TooLarge(f"an event may have at most {limits.max_event_bytes} bytes; this one "
                       f"has {size}", code="event_too_large",
                       detail={"limit_bytes": limits.max_event_bytes, "bytes": size})
    touch(participant)
    if kind == "page_time":  # a page's time goes to its visit (one row a page), not the log
        visits.report(session, participant, detail)
        return
    if not repo.claim_event_room(session, participant.id, size, max_count=limits.max_count,
                                 max_bytes=limits.max_total_bytes):
        raise LimitReached(  # rolls back the touch too: nothing of this request is kept
            f"this participation has stored as many events as it may ({limits.max_count} "
            f"events or {limits.max_total_bytes} bytes); the study itself goes on",
            code="event_limit_reached",
            detail={"max_count": limits.max_count, "max_bytes": limits.max_total_bytes})
    repo.add_event(session, Event(participant_id=participant.id, kind=kind, page=page,
                                  detail=dict(detail), client_time=client_time))
