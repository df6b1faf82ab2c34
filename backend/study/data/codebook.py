"""The export's columns, declared once: the CSV writer and codebook.csv both read them.

Each file of the export is a tuple of ``Column`` (name, type, unit, allowed values,
description). ``csv_chunks`` turns rows (dicts of Python values) into CSV bytes in that
column order and cell format, so the data and its codebook cannot disagree.

Cell format: UTF-8, the csv module's default dialect (comma, ``"`` quoting when needed,
``\\r\\n`` line ends), empty for missing, ``true``/``false``, ISO-8601 UTC times
(``2026-12-13T22:49:46Z``), numbers as Python writes them (``-1.0``, ``0.8333333333333334``).
Free-text columns (anything a participant, a browser or a config author typed) are
neutralised against spreadsheet formulas: a cell starting with ``= + - @``, a tab or a
carriage return gets a leading ``'``. Number columns are never touched.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any, Literal, get_args

from backend.db.repo import ACTIVE_STATUSES
from backend.domain.actions import HumanAction, HumanResponse, RobotAction
from backend.domain.grid import Direction
from backend.study.definitions import PolicyName, StyleName
from backend.study.participation.flow import ENDED, EVENT_KINDS

ColumnType = Literal["integer", "number", "string", "boolean", "datetime"]
FORMULA_STARTS = ("=", "+", "-", "@", "\t", "\r")
FLUSH_BYTES = 64 * 1024  # rows are buffered up to this much, then handed on


@dataclass(frozen=True)
class Column:
    name: str
    type: ColumnType
    description: str
    unit: str = ""
    allowed: tuple[str, ...] = ()
    free_text: bool = False  # typed by a person: neutralised against spreadsheet formulas


def _lower(names: Iterable[str]) -> tuple[str, ...]:
    return tuple(n.lower() for n in names)


STATUSES = (*ACTIVE_STATUSES, "completed", *ENDED)
ROUND_KINDS = ("demo", "practice", "main")
PAGE_KINDS = ("consent", "questionnaire", "instructions", "comprehension", "transition",
              "round", "ranking", "debrief", "complete")
INTERVENTIONS = tuple(a.name.lower() for a in RobotAction if a.intervenes)


def _i(name: str, description: str, unit: str = "") -> Column:
    return Column(name, "integer", description, unit)


def _n(name: str, description: str, unit: str = "") -> Column:
    return Column(name, "number", description, unit)


def _s(name: str, description: str, allowed: tuple[str, ...] = (), *,
       free: bool = False) -> Column:
    return Column(name, "string", description, allowed=allowed, free_text=free)


def _b(name: str, description: str) -> Column:
    return Column(name, "boolean", description, allowed=("true", "false"))


def _t(name: str, description: str) -> Column:
    return Column(name, "datetime", description, unit="UTC")


PARTICIPANT_ID = _s("participant_id", "the participant's public id (participants.csv)")
ROUND_ID = _i("round_id", "the round's id (rounds.csv)")
CONDITION_ID = _s("condition_id", "the condition's id in the study config")

FILES: dict[str, tuple[Column, ...]] = {
    "participants": (
        PARTICIPANT_ID,
        _s("study_slug", "the study"),
        _s("study_version", "first 12 characters of the content hash of the study version "
                            "the participant entered (study_config.yaml)"),
        _s("status", "where the participation stands or how it ended", STATUSES),
        _b("is_bot", "entered by a piloting bot"),
        _b("is_pilot", "entered while the study was in pilot mode"),
        _i("counterbalance_index", "the counterbalance cell (0-based)"),
        _s("condition_order", "main-round conditions in the order met, ';'-joined ids"),
        _s("map_order", "main-round maps in the order played, ';'-joined names"),
        _s("external_id", "the recruitment platform's participant id", free=True),
        _s("recruitment_json", "recruitment parameters captured at entry (JSON object; "
                               "erased when consent was declined)", free=True),
        _t("created_at", "entry"),
        _t("consented_at", "consent given"),
        _t("completed_at", "completion page reached"),
        _t("ended_at", "declined, withdrew, timed out, screened out or failed the checks"),
        _t("last_seen_at", "last request from the participant"),
        _n("duration_s", "from entry to completion (or to the end of an ended "
                         "participation); empty while still in progress", "s"),
        _s("user_agent", "the browser's user agent at entry", free=True),
        _i("comprehension_attempts", "tries at the comprehension check; empty if the study "
                                     "has none or it was not reached"),
        _b("comprehension_passed", "the last try had every answer right (false: the tries "
                                   "ran out)"),
        _i("attention_checks_failed", "attention checks answered other than instructed; "
                                      "empty before the first check"),
        _i("attention_checks_passed", "attention checks answered as instructed"),
        _s("attention_failed_ids", "the failed checks' ids (study config "
                                   "attention_checks.items), ';'-joined"),
        _s("ranking_start_order", "the robots in the order the ranking page showed them "
                                  "first (random per participant), ';'-joined ids"),
        _s("device_json", "the browser window measured at entry: width, height (CSS pixels), "
                          "pointer, touch (JSON object)", free=True),
    ),
    "rounds": (
        ROUND_ID,
        PARTICIPANT_ID,
        _i("round_index", "position among the participant's rounds, from 0"),
        _s("kind", "demo, practice or main round", ROUND_KINDS),
        _i("main_index", "position among the main rounds, from 0; empty otherwise"),
        CONDITION_ID,
        _s("condition_label", "the name participants saw for the robot", free=True),
        _s("policy", "the robot's policy", tuple(get_args(PolicyName))),
        _s("style", "the heuristic's intervention style", tuple(get_args(StyleName))),
        _s("map_name", "the map (never shown to participants)"),
        _i("seed", "the round's random seed (replays the robot's decisions)"),
        _s("status", "playing or finished", ("playing", "finished")),
        _b("reached_goal", "the goal was reached"),
        _i("steps_used", "steps used (moves, detections and interruptions cost steps)",
           "steps"),
        _i("falls", "falls into holes"),
        _i("detections", "sensor uses"),
        _i("interventions", "turns in which the robot intervened"),
        _i("fallbacks", "turns a safe fallback answered instead of the condition's robot "
                        "(steps.fallback says why); such rounds did not get the manipulation"),
        _n("score", "team reward of the finished round: max_steps plus the steps' rewards",
           "points"),
        _t("started_at", "round started"),
        _t("finished_at", "round finished"),
        _n("duration_s", "from start to finish", "s"),
    ),
    "steps": (
        _i("step_id", "the step's id"),
        ROUND_ID,
        PARTICIPANT_ID,
        _i("step_index", "turn number in the round, from 0"),
        _i("seq", "the browser's sequence number for the proposal, from 1"),
        _s("human_action", "the participant's proposal", _lower(a.name for a in HumanAction)),
        _s("human_response", "the proposal judged against the previous turn's intervention",
           _lower(r.name for r in HumanResponse)),
        _s("robot_action", "what the robot did, after the round's rules (an intervention "
                           "they do not allow, as right after an interruption or a detection, "
                           "is no_assist)", _lower(a.name for a in RobotAction)),
        _s("robot_direction", "direction of the robot's move when it took control",
           _lower(d.name for d in Direction)),
        _s("robot_message", "what the robot said", free=True),
        _s("explanation", "the robot's explanation, when it gave one", free=True),
        _i("pos_before", "cell before the turn (row * columns + column)", "cell"),
        _i("pos_after", "cell after the turn", "cell"),
        _b("fell", "fell into a hole this turn"),
        _n("reward", "the turn's team reward (step, fall and detection costs are negative; "
                     "the goal bonus positive)", "points"),
        _i("steps_after", "steps used after the turn", "steps"),
        _b("done", "the round ended with this turn"),
        _t("received_at", "proposal received by the server"),
        _t("decided_at", "robot's decision ready"),
        _n("client_rt_ms", "reaction time measured in the browser", "ms"),
        _n("decision_ms", "time the robot's decision took", "ms"),
        _i("n_sims", "planner simulations run; empty for policies without search"),
        _s("fallback", "why a safe fallback decided instead of the policy (timeout, crash)",
           free=True),
        _n("belief_mean_compliance", "the robot's mean believed compliance over the four "
                                     "intervention types after the turn; empty when the "
                                     "policy has no belief", "probability"),
        *(_n(f"belief_compliance_{kind}", f"the robot's mean believed compliance with "
                                          f"{kind} after the turn", "probability")
          for kind in INTERVENTIONS),
    ),
    "questionnaire_items": (
        PARTICIPANT_ID,
        _s("instrument", "the questionnaire's id (study_config/instruments)"),
        _s("context", "pre_study, round_<round_index> (after that round) or post_study"),
        _i("round_index", "the round the answers follow; empty for pre/post-study"),
        _s("condition_id", "the condition of that round; empty for pre/post-study"),
        _s("item_id", "the item's id in the instrument"),
        _s("value", "the answer as given (scale point, option value, number or text)",
           free=True),
        _n("numeric", "the answer as a number (scale and number items)"),
        _n("scored", "the value analyses use: reverse-keyed items reversed "
                     "(points + 1 - answer)"),
        _b("reverse_keyed", "the item is reverse-keyed; empty when the instrument file no "
                            "longer has the item"),
        _t("answered_at", "answer stored"),
    ),
    "questionnaire_scores": (
        PARTICIPANT_ID,
        _s("instrument", "the questionnaire's id"),
        _s("scale", "the scale scored (the instrument's id: all its items)"),
        _s("context", "as in questionnaire_items.csv"),
        _i("round_index", "as in questionnaire_items.csv"),
        _s("condition_id", "as in questionnaire_items.csv"),
        _n("score", "mean of the scale's scored items (reverse-keyed items reversed)",
           "scale points"),
        _i("n_items", "items answered and averaged"),
    ),
    "rankings": (
        PARTICIPANT_ID,
        CONDITION_ID,
        _s("condition_label", "the name participants saw for the robot", free=True),
        _i("rank", "1 = most preferred"),
        _i("n_conditions", "conditions the participant ranked"),
    ),
    "events": (
        _i("event_id", "the event's id"),
        PARTICIPANT_ID,
        _s("kind", "what the browser reported",
           tuple(k for k in EVENT_KINDS if k != "page_time")),  # page times: pages.csv
        _s("page", "the page it happened on, as the browser named it", free=True),
        _s("detail_json", "details the browser sent (JSON object)", free=True),
        _t("client_time", "the browser's clock at the event"),
        _t("created_at", "event stored by the server"),
    ),
    "pages": (
        PARTICIPANT_ID,
        _i("page_number", "the page's position in the participant's plan, from 1 (the "
                          "progress bar's page number)"),
        _s("kind", "the kind of page", PAGE_KINDS),
        _s("name", "its instrument, round (round_<index>) or transition; empty otherwise"),
        _t("entered_at", "the server first showed the page"),
        _t("left_at", "the participant went on from it (or ended there)"),
        _n("server_s", "left_at minus entered_at", "s"),
        _n("active_s", "time the page was visible and focused in the browser, summed over "
                       "reloads (as the browser reported it)", "s"),
        _n("hidden_s", "time the page was open but hidden or unfocused", "s"),
        _i("shown_count", "page loads the browser reported (more than 1: reloaded or "
                          "reopened)"),
    ),
    "codebook": (
        _s("file", "the file the column is in"),
        _s("column", "the column's name"),
        _s("type", "how to read the cell", tuple(get_args(ColumnType))),
        _s("unit", "unit of measurement, if any"),
        _s("allowed_values", "the only values the column takes (';'-joined); empty if free"),
        _s("description", "what the column means"),
    ),
}
DATA_FILES = tuple(name for name in FILES if name != "codebook")


def codebook_rows() -> Iterator[dict[str, Any]]:
    """One row per column of every CSV file of the export (codebook.csv included)."""
    for file, columns in FILES.items():
        for column in columns:
            yield {"file": f"{file}.csv", "column": column.name, "type": column.type,
                   "unit": column.unit, "allowed_values": ";".join(column.allowed),
                   "description": column.description}


# --- values and cells ----------------------------------------------------------------------
def as_utc(moment: datetime | None) -> datetime | None:
    """Aware UTC; SQLite gives back naive datetimes, which are UTC here."""
    if moment is None:
        return None
    return moment.replace(tzinfo=UTC) if moment.tzinfo is None else moment.astimezone(UTC)


def iso_utc(moment: datetime) -> str:
    """``2026-12-13T22:49:46Z`` (whole seconds)."""
    aware = moment.replace(tzinfo=UTC) if moment.tzinfo is None else moment.astimezone(UTC)
    return aware.strftime("%Y-%m-%dT%H:%M:%SZ")


def joined(values: Iterable[Any] | None) -> str | None:
    """A list cell: the values ``;``-joined."""
    return None if values is None else ";".join(str(v) for v in values)


def as_json(value: Any) -> str | None:
    """A JSON cell: compact, keys sorted, non-ASCII kept as is."""
    if value is None:
        return None
    return json.dumps(value, sort_keys=True, ensure_ascii=False, separators=(",", ":"))


def neutralise(text: str) -> str:
    return "'" + text if text.startswith(FORMULA_STARTS) else text


def format_cell(column: Column, value: Any) -> str:
    if value is None:
        return ""
    kind = column.type
    if kind == "boolean":
        return "true" if value else "false"
    if kind == "integer":
        return str(int(value))
    if kind == "number":
        number = float(value)
        return repr(number) if math.isfinite(number) else ""
    if kind == "datetime":
        return iso_utc(value)
    text = str(value)
    return neutralise(text) if column.free_text else text


def csv_chunks(file: str, rows: Iterable[Mapping[str, Any]],
               counts: dict[str, int] | None = None) -> Iterator[bytes]:
    """One file's CSV bytes, a buffer at a time; once done, ``counts["<file>.csv"]`` holds
    the number of data rows."""
    columns = FILES[file]
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow([c.name for c in columns])
    n = 0
    for row in rows:
        writer.writerow([format_cell(c, row[c.name]) for c in columns])
        n += 1
        if buffer.tell() >= FLUSH_BYTES:
            yield buffer.getvalue().encode("utf-8")
            buffer.seek(0)
            buffer.truncate()
    yield buffer.getvalue().encode("utf-8")
    if counts is not None:
        counts[f"{file}.csv"] = n
