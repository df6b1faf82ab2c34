"""Time on every page: the server notes when it first shows a page of the participant's plan
and when they leave it; the browser reports its active and hidden time there
(``page_time`` events, each the time since its previous report), which are summed.

A report may arrive after the participant moved on (it is sent as the page unloads), so it
may name any page up to the current one; a later page is refused.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from sqlalchemy.orm import Session

from backend.db import repo
from backend.db.models import PageVisit, Participant
from backend.study.errors import InvalidRequest
from backend.study.participation.common import now

MAX_REPORT_MS = 86_400_000.0  # a day: one report covers at most the time since the last


def page_name(page: Mapping[str, Any]) -> str | None:
    """What the page is about, for the export: its instrument, round or transition."""
    if "instrument" in page:
        return str(page["instrument"])
    if page["kind"] == "round":
        return f"round_{page['round_index']}"
    return page.get("name")


def shown(session: Session, participant: Participant) -> None:
    """The current page is being shown: note when it was first (nothing if already noted)."""
    _note(session, participant, min(participant.page_index, len(participant.plan) - 1))


def _note(session: Session, participant: Participant, index: int) -> None:
    """The visit row of page ``index``, entered now, unless there is one."""
    if repo.page_visit(session, participant.id, index) is not None:
        return
    page = participant.plan[index]
    session.add(PageVisit(participant_id=participant.id, page_index=index, kind=page["kind"],
                          name=page_name(page), entered_at=now(), shown_count=0))
    session.flush()


def left(session: Session, participant: Participant, page_index: int) -> None:
    repo.close_visit(session, participant.id, page_index, now())


def report(session: Session, participant: Participant, detail: Mapping[str, Any]) -> None:
    """A browser's ``page_time`` report: ``{"step": <page number, 1-based>, "active_ms",
    "hidden_ms", "shown": 0 or 1}`` (shown: this report is the first of a page load)."""
    if set(detail) - {"step", "active_ms", "hidden_ms", "shown"}:
        raise InvalidRequest("a page_time report has step, active_ms, hidden_ms and shown only",
                             detail={"detail": sorted(set(detail))})
    step = detail.get("step")
    if not isinstance(step, int) or isinstance(step, bool) or not (
            1 <= step <= min(participant.page_index + 1, len(participant.plan))):
        raise InvalidRequest("step must be the number of a page the participant has reached",
                             detail={"step": step})
    times = [_ms(detail, name) for name in ("active_ms", "hidden_ms")]
    first = detail.get("shown", 0)
    if first not in (0, 1) or isinstance(first, bool):
        raise InvalidRequest("shown must be 0 or 1", detail={"shown": first})
    index = step - 1
    _note(session, participant, index)
    repo.add_visit_time(session, participant.id, index, active_ms=times[0],
                        hidden_ms=times[1], shown=first)


def _ms(detail: Mapping[str, Any], name: str) -> float:
    value = detail.get(name)
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(
            value) or not 0 <= value <= MAX_REPORT_MS:
        raise InvalidRequest(f"{name} must be a number of milliseconds from 0 to a day",
                             detail={name: value if isinstance(value, int | float) else None})
    return float(value)
