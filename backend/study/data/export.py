"""The study data export: one tidy CSV per table, a codebook and the config snapshot.

``iter_rows`` gives one table's rows as Python values, ``write_directory``/``write_zip``
write the export to disk, ``stream_zip`` yields it as ZIP bytes for a streaming response.
No table is ever held whole: rows come from the database in batches
(``backend.db.export_queries``) and are written as they come; the ZIP goes to an unseekable
sink emptied after every write (its entries carry data descriptors). All queries of one
export see one database snapshot, so ids agree across files while participants play.
Bots and pilot participants are left out unless asked for; declined and withdrawn
participants stay in with their status (a flow diagram needs them). docs/export.md has more.
"""

from __future__ import annotations

import os
import secrets
import shutil
import zipfile
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import yaml
from sqlalchemy.engine import Row
from sqlalchemy.orm import Session

from backend.db import export_queries as q
from backend.study.data.codebook import (
    DATA_FILES,
    INTERVENTIONS,
    as_json,
    as_utc,
    codebook_rows,
    csv_chunks,
    iso_utc,
    joined,
)
from backend.study.data.pages import page_rows, participant_extras, seconds
from backend.study.data.scoring import Answer, reverse_keyed, scores_by_participant
from backend.study.definitions import INSTRUMENTS_DIR
from backend.study.definitions.instruments import Instrument, load_instruments
from backend.study.errors import Conflict, InvalidRequest, NotFound

TABLES: tuple[str, ...] = DATA_FILES
CONFIG_FILE = "study_config.yaml"
CODEBOOK_FILE = "codebook.csv"
FILE_NAMES: tuple[str, ...] = (*(f"{t}.csv" for t in TABLES), CODEBOOK_FILE, CONFIG_FILE)

Rows = Iterator[dict[str, Any]]


@dataclass(frozen=True)
class _Export:
    """What one export needs besides the rows: the study's versions and instruments."""

    slug: str
    versions: Sequence[Row[Any]]
    labels: Mapping[int, Mapping[str, str]]  # study version id -> condition id -> label
    instruments: Mapping[str, Instrument]
    include_bots: bool
    include_pilots: bool

    def filters(self) -> dict[str, bool]:
        return {"include_bots": self.include_bots, "include_pilots": self.include_pilots}

    def label(self, study_id: int, condition_id: str | None) -> str | None:
        return self.labels.get(study_id, {}).get(condition_id or "")


def _prepare(session: Session, slug: str, include_bots: bool, include_pilots: bool,
             instruments: Mapping[str, Instrument] | None) -> _Export:
    q.begin_consistent_read(session)
    versions = q.study_versions(session, slug)
    if not versions:
        raise NotFound(f"there is no study called {slug!r} in this database",
                       code="unknown_study", detail={"study": slug})
    return _Export(slug=slug, versions=versions,
                   labels={v.id: condition_labels(v.config) for v in versions},
                   instruments=(instruments if instruments is not None
                                else load_instruments(INSTRUMENTS_DIR)),
                   include_bots=include_bots, include_pilots=include_pilots)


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


# --- values -----------------------------------------------------------------------------
def _compliance(belief: Mapping[str, Any] | None) -> dict[str, float | None]:
    means = belief.get("mean_compliance") if isinstance(belief, Mapping) else None
    per_kind: dict[str, float | None] = {
        f"belief_compliance_{kind}": (float(means[kind]) if isinstance(means, Mapping)
                                      and means.get(kind) is not None else None)
        for kind in INTERVENTIONS}
    known = [v for v in per_kind.values() if v is not None]
    return {"belief_mean_compliance": sum(known) / len(known) if known else None, **per_kind}


# --- rows of each table -----------------------------------------------------------------
def _participants(session: Session, ex: _Export) -> Rows:
    for r in q.participant_rows(session, ex.slug, **ex.filters()):
        yield {
            "participant_id": r.public_id, "study_slug": r.study_slug,
            "study_version": r.content_hash[:12], "status": r.status, "is_bot": r.is_bot,
            "is_pilot": r.is_pilot, "counterbalance_index": r.counterbalance_index,
            "condition_order": joined(r.condition_order), "map_order": joined(r.map_order),
            "external_id": r.external_id, "recruitment_json": as_json(r.recruitment),
            "created_at": as_utc(r.created_at), "consented_at": as_utc(r.consented_at),
            "completed_at": as_utc(r.completed_at), "ended_at": as_utc(r.ended_at),
            "last_seen_at": as_utc(r.last_seen_at),
            "duration_s": seconds(r.created_at, r.completed_at or r.ended_at),
            "user_agent": r.user_agent, **participant_extras(r),
        }


def _rounds(session: Session, ex: _Export) -> Rows:
    for r in q.round_rows(session, ex.slug, **ex.filters()):
        yield {
            "round_id": r.id, "participant_id": r.public_id, "round_index": r.index,
            "kind": r.kind, "main_index": r.main_index, "condition_id": r.condition_id,
            "condition_label": ex.label(r.study_id, r.condition_id), "policy": r.policy,
            "style": r.style, "map_name": r.map_name, "seed": r.seed, "status": r.status,
            "reached_goal": r.reached_goal, "steps_used": r.steps_used, "falls": r.falls,
            "detections": r.detections, "interventions": r.interventions,
            "fallbacks": r.fallbacks, "score": r.score,
            "started_at": as_utc(r.started_at), "finished_at": as_utc(r.finished_at),
            "duration_s": seconds(r.started_at, r.finished_at),
        }


def _steps(session: Session, ex: _Export) -> Rows:
    for r in q.step_rows(session, ex.slug, **ex.filters()):
        yield {
            "step_id": r.id, "round_id": r.round_id, "participant_id": r.public_id,
            "step_index": r.index, "seq": r.seq, "human_action": r.human_action,
            "human_response": r.human_response, "robot_action": r.robot_action,
            "robot_direction": r.robot_direction, "robot_message": r.robot_message,
            "explanation": r.explanation, "pos_before": r.pos_before,
            "pos_after": r.pos_after, "fell": r.fell, "reward": r.reward,
            "steps_after": r.steps_after, "done": r.done,
            "received_at": as_utc(r.received_at), "decided_at": as_utc(r.decided_at),
            "client_rt_ms": r.client_rt_ms, "decision_ms": r.decision_ms,
            "n_sims": r.n_sims, "fallback": r.fallback, **_compliance(r.belief),
        }


def _items(session: Session, ex: _Export) -> Rows:
    for r in q.answer_rows(session, ex.slug, **ex.filters()):
        yield {
            "participant_id": r.public_id, "instrument": r.instrument, "context": r.context,
            "round_index": r.round_index, "condition_id": r.condition_id,
            "item_id": r.item_id, "value": r.value, "numeric": r.numeric,
            "scored": r.scored,
            "reverse_keyed": reverse_keyed(ex.instruments, r.instrument, r.item_id),
            "answered_at": as_utc(r.created_at),
        }


def _scores(session: Session, ex: _Export) -> Rows:
    answers = ((r.public_id, Answer(instrument=r.instrument, context=r.context,
                                    round_index=r.round_index, condition_id=r.condition_id,
                                    item_id=r.item_id, scored=r.scored))
               for r in q.answer_rows(session, ex.slug, by_participant=True, **ex.filters()))
    for participant, s in scores_by_participant(answers, ex.instruments):
        yield {"participant_id": participant, "instrument": s.instrument, "scale": s.scale,
               "context": s.context, "round_index": s.round_index,
               "condition_id": s.condition_id, "score": s.score, "n_items": s.n_items}


def _rankings(session: Session, ex: _Export) -> Rows:
    for r in q.ranking_rows(session, ex.slug, **ex.filters()):
        yield {"participant_id": r.public_id, "condition_id": r.item_id,
               "condition_label": ex.label(r.study_id, r.item_id),
               "rank": int(r.numeric), "n_conditions": r.n_conditions}


def _events(session: Session, ex: _Export) -> Rows:
    for r in q.event_rows(session, ex.slug, **ex.filters()):
        yield {"event_id": r.id, "participant_id": r.public_id, "kind": r.kind,
               "page": r.page, "detail_json": as_json(r.detail),
               "client_time": as_utc(r.client_time), "created_at": as_utc(r.created_at)}


_BUILDERS: dict[str, Callable[[Session, _Export], Rows]] = {
    "participants": _participants, "rounds": _rounds, "steps": _steps,
    "questionnaire_items": _items, "questionnaire_scores": _scores, "rankings": _rankings,
    "events": _events, "pages": lambda session, ex: page_rows(session, ex.slug, ex.filters()),
}


def iter_rows(session: Session, study_slug: str, table: str, *, include_bots: bool = False,
              include_pilots: bool = False,
              instruments: Mapping[str, Instrument] | None = None) -> Rows:
    """One table's rows, lazily, keyed by the codebook's column names. The study is looked
    up at once (``NotFound``), the rows only as they are consumed."""
    if table not in _BUILDERS:
        raise InvalidRequest(f"there is no export table {table!r}; the tables are "
                             f"{', '.join(TABLES)}", detail={"table": table})
    export = _prepare(session, study_slug, include_bots, include_pilots, instruments)
    return _BUILDERS[table](session, export)


# --- the files ----------------------------------------------------------------------------
class _Dumper(yaml.SafeDumper):
    """Multi-line text (consent forms) as YAML block literals, readable in the file."""


def _str_block(dumper: yaml.SafeDumper, text: str) -> yaml.ScalarNode:
    return dumper.represent_scalar("tag:yaml.org,2002:str", text,
                                   style="|" if "\n" in text else None)


_Dumper.add_representer(str, _str_block)


def config_yaml(ex: _Export) -> str:
    n = len(ex.versions)
    parts = [f"# Study {ex.slug!r}: {n} configuration version(s), oldest first, one YAML "
             "document each.\n# content_hash = SHA-256 of the document as JSON with sorted "
             "keys and no spaces\n# (json.dumps(doc, sort_keys=True, separators=(',', ':'), "
             "ensure_ascii=False)).\n"]
    for i, version in enumerate(ex.versions, start=1):
        recorded = iso_utc(version.created_at)
        parts.append(f"# version {i} of {n}: study_version {version.content_hash[:12]}\n"
                     f"# content_hash: {version.content_hash}\n"
                     f"# recorded_at: {recorded}\n---\n")
        parts.append(yaml.dump(version.config, Dumper=_Dumper, sort_keys=False,
                               allow_unicode=True, width=100))
    return "".join(parts)


def _files(session: Session, ex: _Export, counts: dict[str, int]
           ) -> Iterator[tuple[str, Iterator[bytes]]]:
    """(file name, its bytes) for every file of the export, in order; ``counts`` fills up
    with the rows written as each file's bytes are used up."""
    for table in (*TABLES, "codebook"):
        rows = codebook_rows() if table == "codebook" else _BUILDERS[table](session, ex)
        yield f"{table}.csv", csv_chunks(table, rows, counts)
    counts[CONFIG_FILE] = len(ex.versions)
    yield CONFIG_FILE, iter([config_yaml(ex).encode("utf-8")])


class _Sink:
    """A write-only, unseekable file for zipfile: what is written is taken out by ``drain``."""

    def __init__(self) -> None:
        self._parts: list[bytes] = []
        self._position = 0

    def write(self, data: bytes, /) -> int:
        self._parts.append(bytes(data))
        self._position += len(data)
        return len(data)

    def tell(self) -> int:
        return self._position

    def flush(self) -> None:
        pass

    def close(self) -> None:
        pass

    def drain(self) -> bytes:
        data = b"".join(self._parts)
        self._parts.clear()
        return data


def zip_chunks(files: Iterable[tuple[str, Iterable[bytes]]]) -> Iterator[bytes]:
    """A ZIP archive of ``(name, bytes)`` files as it is written: each piece is handed on as
    soon as zipfile has written it, and a file is read only as far as written so far."""
    sink = _Sink()
    stamp = datetime.now(UTC).timetuple()[:6]
    with zipfile.ZipFile(sink, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        for name, chunks in files:
            info = zipfile.ZipInfo(name, date_time=stamp)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            with archive.open(info, "w") as entry:
                for chunk in chunks:
                    entry.write(chunk)
                    if data := sink.drain():
                        yield data
            if data := sink.drain():
                yield data
    yield sink.drain()  # the central directory


def stream_zip(session: Session, study_slug: str, *, include_bots: bool = False,
               include_pilots: bool = False,
               instruments: Mapping[str, Instrument] | None = None) -> Iterator[bytes]:
    """The export as ZIP bytes, produced while they are sent. An unknown study raises
    ``NotFound`` here, before the first byte, so a web route can still answer 404. The
    session must stay open until the iterator is used up (see ``stream_zip_own_session``)."""
    export = _prepare(session, study_slug, include_bots, include_pilots, instruments)
    return zip_chunks(_files(session, export, {}))


def stream_zip_own_session(sessions: Callable[[], Session], study_slug: str, *,
                           include_bots: bool = False, include_pilots: bool = False,
                           instruments: Mapping[str, Instrument] | None = None
                           ) -> Iterator[bytes]:
    """``stream_zip`` in a session of its own, closed when the stream ends: for a
    StreamingResponse, which runs after the request's own session is gone."""
    session = sessions()
    try:
        return _closing(session, stream_zip(session, study_slug, include_bots=include_bots,
                                            include_pilots=include_pilots,
                                            instruments=instruments))
    except BaseException:
        session.close()
        raise


def _closing(session: Session, chunks: Iterator[bytes]) -> Iterator[bytes]:
    with session:
        yield from chunks


# --- writing to disk ------------------------------------------------------------------------
def _staging_path(target: Path) -> Path:
    """A hidden sibling to write into first (plain permissions, unlike tempfile's 0600)."""
    return target.parent / f".{target.name}.partial-{secrets.token_hex(4)}"


def _refuse_unless_free(target: Path, force: bool) -> None:
    if target.exists() and not target.is_dir():
        raise Conflict(f"{target} exists and is not a directory", code="output_exists",
                       detail={"path": str(target)})
    if target.is_dir() and any(target.iterdir()) and not force:
        raise Conflict(f"{target} exists and is not empty; export into a new directory or "
                       "overwrite its export files with force (--force)",
                       code="output_exists", detail={"path": str(target)})


def write_directory(session: Session, study_slug: str, out_dir: str | os.PathLike[str], *,
                    include_bots: bool = False, include_pilots: bool = False,
                    force: bool = False,
                    instruments: Mapping[str, Instrument] | None = None) -> dict[str, int]:
    """Write the export's files into ``out_dir``; returns rows written per file (for
    study_config.yaml: the number of versions). The files are written next to it first and
    moved in only when all are complete, so a failed export leaves ``out_dir`` as it was."""
    export = _prepare(session, study_slug, include_bots, include_pilots, instruments)
    target = Path(out_dir)
    _refuse_unless_free(target, force)
    target.parent.mkdir(parents=True, exist_ok=True)
    staging = _staging_path(target)
    staging.mkdir()
    counts: dict[str, int] = {}
    try:
        for name, chunks in _files(session, export, counts):
            with open(staging / name, "wb") as out:
                out.writelines(chunks)
        if not target.exists():
            staging.rename(target)
            return counts
        for name in counts:
            os.replace(staging / name, target / name)
        staging.rmdir()
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return counts


def write_zip(session: Session, study_slug: str, out_path: str | os.PathLike[str], *,
              include_bots: bool = False, include_pilots: bool = False, force: bool = False,
              instruments: Mapping[str, Instrument] | None = None) -> dict[str, int]:
    """Write the export as one ZIP file (first to a temporary name next to it)."""
    export = _prepare(session, study_slug, include_bots, include_pilots, instruments)
    target = Path(out_path)
    if target.exists() and not force:
        raise Conflict(f"{target} already exists; choose another path or overwrite it with "
                       "force (--force)", code="output_exists", detail={"path": str(target)})
    target.parent.mkdir(parents=True, exist_ok=True)
    staging = _staging_path(target)
    counts: dict[str, int] = {}
    try:
        with open(staging, "xb") as out:
            out.writelines(zip_chunks(_files(session, export, counts)))
        os.replace(staging, target)
    finally:
        staging.unlink(missing_ok=True)
    return counts
