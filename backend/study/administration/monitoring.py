"""What the dashboard shows about the robots' answers: capacity, live queue, response times.

Response time here is what the participant waits: from the move arriving at the server to the
answer being written (the robot's decision, the hold to the common answer time, the write).
Percentiles are per condition over a recent window, so a slow or failing robot shows at once
(a fallback is a turn the condition's robot did not answer: it is counted, and the export
counts it per round).
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass
from datetime import datetime, timedelta

from sqlalchemy.orm import Session

from backend.db import admin_repo, repo
from backend.study.administration.service import aware, now_utc
from backend.study.decisions.capacity import MachineShare
from backend.study.definitions import StudyConfig

WINDOW_MINUTES = 15


@dataclass(frozen=True)
class ConditionTimes:
    condition: str
    moves: int
    p50_ms: float
    p95_ms: float
    max_ms: float
    fallbacks: int


@dataclass(frozen=True)
class DecisionHealth:
    capacity: int | None  # None: not measured (calibration off or still running)
    playing: int  # participants in the study now (seen within its active window)
    in_pool: int  # decisions being computed or waiting beside a busy worker (all studies)
    queued: int  # decisions waiting for a place in the pool (all studies)
    window_minutes: int
    conditions: tuple[ConditionTimes, ...]
    # on Celery: what the workers on each machine serve
    parts: tuple[MachineShare, ...] = ()

    @property
    def fallbacks(self) -> int:
        return sum(c.fallbacks for c in self.conditions)


def decision_health(session: Session, config: StudyConfig, *, capacity: int | None,
                    pool: dict[str, int], parts: tuple[MachineShare, ...] = (),
                    window_minutes: int = WINDOW_MINUTES,
                    now: datetime | None = None) -> DecisionHealth:
    now = now or now_utc()
    rows = admin_repo.decision_times(session, config.slug, now - timedelta(minutes=window_minutes))
    waits: dict[str, list[float]] = defaultdict(list)
    fallbacks: dict[str, int] = defaultdict(int)
    for condition, received, decided, fallback in rows:
        waits[condition].append((aware(decided) - aware(received)).total_seconds() * 1e3)
        fallbacks[condition] += fallback is not None
    order = [c.id for c in (*config.inline_conditions, *config.conditions)]
    conditions = tuple(
        ConditionTimes(c, len(waits[c]), _pct(waits[c], 50), _pct(waits[c], 95),
                       max(waits[c]), fallbacks[c])
        for c in sorted(waits, key=lambda c: (order.index(c) if c in order else len(order), c)))
    playing = repo.count_playing(session, config.slug,
                                 now - timedelta(seconds=config.capacity.active_window_s))
    return DecisionHealth(capacity, playing, pool.get("in_pool", 0), pool.get("queued", 0),
                          window_minutes, conditions, parts)


def _pct(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, max(0, round(q / 100 * len(ordered)) - 1))]
