"""The rows of each table read from the database, keyed by the codebook's column names.

``iter_rows`` gives one table's rows as Python values. Rows come from the database in batches
(``backend.db.export_queries``) and are turned into cells as they come. An erased
participant's personal fields (external id, recruitment parameters, user agent, device) are
written blank whatever the database still holds.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from sqlalchemy.engine import Row
from sqlalchemy.orm import Session

from backend.db import export_queries as q
from backend.study.data.cells import as_json, as_utc, joined
from backend.study.data.codebook import DATA_FILES
from backend.study.data.columns_play import INTERVENTIONS
from backend.study.data.knowledge import BoardsBefore, knowledge_columns, layout_columns
from backend.study.data.pages import page_rows, participant_extras, seconds
from backend.study.data.scoring import Answer, ScaleScore, reverse_keyed, scores_by_participant
from backend.study.definitions import INSTRUMENTS_DIR
from backend.study.definitions.instruments import Instrument, load_instruments
from backend.study.errors import InvalidRequest, NotFound

Rows = Iterator[dict[str, Any]]
PERSONAL_FIELDS = ("external_id", "recruitment_json", "user_agent", "device_json")


@dataclass(frozen=True)
class Export:
    """What one export needs besides the rows: the study's versions and instruments."""

    slug: str
    versions: Sequence[Row[Any]]
    labels: Mapping[int, Mapping[str, str]]  # study version id -> condition id -> label
    instruments: Mapping[str, Instrument]
    include_bots: bool
    include_pilots: bool
    own_transaction: bool  # the export began the session's transaction (and may end it)

    def filters(self) -> dict[str, bool]:
        return {"include_bots": self.include_bots, "include_pilots": self.include_pilots}

    def label(self, study_id: int, condition_id: str | None) -> str | None:
        return self.labels.get(study_id, {}).get(condition_id or "")

    def configs(self) -> list[Mapping[str, Any]]:
        return [v.config for v in self.versions if isinstance(v.config, Mapping)]


def prepare(session: Session, slug: str, include_bots: bool, include_pilots: bool,
            instruments: Mapping[str, Instrument] | None) -> Export:
    own = not session.in_transaction()
    q.begin_consistent_read(session)
    versions = q.study_versions(session, slug)
    if not versions:
        raise NotFound(f"there is no study called {slug!r} in this database",
                       code="unknown_study", detail={"study": slug})
    return Export(slug=slug, versions=versions,
                  labels={v.id: condition_labels(v.config) for v in versions},
                  instruments=(instruments if instruments is not None
                               else load_instruments(INSTRUMENTS_DIR)),
                  include_bots=include_bots, include_pilots=include_pilots,
                  own_transaction=own)


def condition_labels(config: Mapping[str, Any]) -> dict[str, str]:
    """Condition id -> participant-facing label from a stored config snapshot, read loosely:
    an old snapshot need not pass today's validation to be exported."""
    labels: dict[str, str] = {}
    warmups = [config.get("demo"), *(config.get("practice") or [])]
    inline = [w.get("condition") for w in warmups if isinstance(w, dict)]
    for condition in [*(config.get("conditions") or []), *inline]:
        if isinstance(condition, dict) and "id" in condition:
            labels.setdefault(str(condition["id"]), str(condition.get("label", "")))
    return labels


def _plus_one(index: int | None) -> int | None:
    return None if index is None else index + 1


def _compliance(belief: Mapping[str, Any] | None) -> dict[str, float | None]:
    means = belief.get("mean_compliance") if isinstance(belief, Mapping) else None
    per_kind: dict[str, float | None] = {
        f"belief_compliance_{kind}": (float(means[kind]) if isinstance(means, Mapping)
                                      and means.get(kind) is not None else None)
        for kind in INTERVENTIONS}
    known = [v for v in per_kind.values() if v is not None]
    return {"belief_mean_compliance": sum(known) / len(known) if known else None, **per_kind}


# --- rows of each table -----------------------------------------------------------------
def participant_row(r: Row[Any]) -> dict[str, Any]:
    row = {
        "participant_id": r.public_id, "study_slug": r.study_slug,
        "study_version": r.content_hash[:12], "status": r.status, "is_bot": r.is_bot,
        "is_pilot": r.is_pilot, "counterbalance_index": r.counterbalance_index,
        "counterbalance_cell": _plus_one(r.counterbalance_index),
        "condition_order": joined(r.condition_order), "map_order": joined(r.map_order),
        "external_id": r.external_id, "recruitment_json": as_json(r.recruitment),
        "created_at": as_utc(r.created_at), "consented_at": as_utc(r.consented_at),
        "completed_at": as_utc(r.completed_at), "ended_at": as_utc(r.ended_at),
        "last_seen_at": as_utc(r.last_seen_at),
        "duration_s": seconds(r.created_at, r.completed_at or r.ended_at),
        "user_agent": r.user_agent, "excluded_reason": r.excluded_reason,
        "excluded_at": as_utc(r.excluded_at), "excluded_by": r.excluded_by,
        "erased_at": as_utc(r.erased_at), **participant_extras(r),
    }
    if r.erased_at is not None:
        row.update(dict.fromkeys(PERSONAL_FIELDS))
    return row


def _participants(session: Session, ex: Export) -> Rows:
    for r in q.participant_rows(session, ex.slug, **ex.filters()):
        yield participant_row(r)


def _rounds(session: Session, ex: Export) -> Rows:
    for r in q.round_rows(session, ex.slug, **ex.filters()):
        yield {
            "round_id": r.id, "participant_id": r.public_id, "round_index": r.round_index,
            "round_number": r.round_index + 1, "kind": r.kind, "main_index": r.main_index,
            "main_round_number": _plus_one(r.main_index), "condition_id": r.condition_id,
            "condition_label": ex.label(r.study_id, r.condition_id), "policy": r.policy,
            "style": r.style, "map_name": r.map_name,
            "map_source": r.map_source, "map_seed": r.map_seed,
            **layout_columns(r.map_name, r.map_text),
            "seed": r.seed, "status": r.status, "reached_goal": r.reached_goal,
            "steps_used": r.steps_used, "falls": r.falls, "detections": r.detections,
            "interventions": r.interventions, "fallbacks": r.fallbacks, "score": r.score,
            "started_at": as_utc(r.started_at), "finished_at": as_utc(r.finished_at),
            "duration_s": seconds(r.started_at, r.finished_at),
        }


def _steps(session: Session, ex: Export) -> Rows:
    boards = BoardsBefore()
    for r in q.step_rows(session, ex.slug, **ex.filters()):
        board = boards.before(r.round_id, r.map_name, r.map_text, r.rules, r.response)
        yield {
            "step_id": r.id, "round_id": r.round_id, "participant_id": r.public_id,
            "step_index": r.step_index, "turn_number": r.step_index + 1, "seq": r.seq,
            "human_action": r.human_action, "human_response": r.human_response,
            "robot_action": r.robot_action, "robot_direction": r.robot_direction,
            "robot_message": r.robot_message, "explanation": r.explanation,
            "pos_before": r.pos_before, "pos_after": r.pos_after,
            **knowledge_columns(board, r.pos_before, r.human_action),
            "fell": r.fell, "reward": r.reward, "steps_after": r.steps_after, "done": r.done,
            "received_at": as_utc(r.received_at), "decided_at": as_utc(r.decided_at),
            "client_rt_ms": r.client_rt_ms, "decision_ms": r.decision_ms,
            "response_ms": r.response_ms, "n_sims": r.n_sims, "fallback": r.fallback,
            **_compliance(r.belief),
        }


def _items(session: Session, ex: Export) -> Rows:
    for r in q.answer_rows(session, ex.slug, **ex.filters()):
        yield {
            "participant_id": r.public_id, "instrument": r.instrument, "context": r.context,
            "round_index": r.round_index, "round_number": _plus_one(r.round_index),
            "condition_id": r.condition_id, "item_id": r.item_id, "value": r.value,
            "numeric": r.numeric, "scored": r.scored,
            "reverse_keyed": reverse_keyed(ex.instruments, r.instrument, r.item_id),
            "answered_at": as_utc(r.created_at),
        }


def scale_scores(session: Session, ex: Export
                 ) -> Iterator[tuple[tuple[int, str], ScaleScore]]:
    """((database id, public id), score) for every scored scale, one participant after
    another (in database id order)."""
    answers = (((r.participant_id, r.public_id), Answer(instrument=r.instrument, context=r.context,
                                    round_index=r.round_index, condition_id=r.condition_id,
                                    item_id=r.item_id, scored=r.scored))
               for r in q.answer_rows(session, ex.slug, by_participant=True, **ex.filters()))
    return scores_by_participant(answers, ex.instruments)


def _scores(session: Session, ex: Export) -> Rows:
    for (_, participant), s in scale_scores(session, ex):
        yield {"participant_id": participant, "instrument": s.instrument, "scale": s.scale,
               "context": s.context, "round_index": s.round_index,
               "round_number": _plus_one(s.round_index), "condition_id": s.condition_id,
               "score": s.score, "n_items": s.n_items}


def _rankings(session: Session, ex: Export) -> Rows:
    for r in q.ranking_rows(session, ex.slug, **ex.filters()):
        yield {"participant_id": r.public_id, "condition_id": r.item_id,
               "condition_label": ex.label(r.study_id, r.item_id),
               "rank": int(r.numeric), "n_conditions": r.n_conditions}


def _events(session: Session, ex: Export) -> Rows:
    for r in q.event_rows(session, ex.slug, **ex.filters()):
        yield {"event_id": r.id, "participant_id": r.public_id, "kind": r.kind,
               "page": r.page, "detail_json": as_json(r.detail),
               "client_time": as_utc(r.client_time), "created_at": as_utc(r.created_at)}


BUILDERS: dict[str, Callable[[Session, Export], Rows]] = {
    "participants": _participants, "rounds": _rounds, "steps": _steps,
    "questionnaire_items": _items, "questionnaire_scores": _scores, "rankings": _rankings,
    "events": _events, "pages": lambda session, ex: page_rows(session, ex.slug, ex.filters()),
}


def iter_rows(session: Session, study_slug: str, table: str, *, include_bots: bool = False,
              include_pilots: bool = False,
              instruments: Mapping[str, Instrument] | None = None) -> Rows:
    """One table's rows, lazily, keyed by the codebook's column names. The study is looked
    up at once (``NotFound``), the rows only as they are consumed."""
    if table not in BUILDERS:
        raise InvalidRequest(f"there is no export table {table!r}; the tables are "
                             f"{', '.join(DATA_FILES)}", detail={"table": table})
    export = prepare(session, study_slug, include_bots, include_pilots, instruments)
    return BUILDERS[table](session, export)
