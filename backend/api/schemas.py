"""Request and response bodies of the JSON API (what /docs shows).

Every request model is strict: a JSON value must already have the documented type (``"yes"``
is not ``true``, ``true`` is not the number 1, ``"1"`` is not 1). Every text a request carries
refuses the NUL character, which PostgreSQL cannot store, and the free-form JSON objects
(questionnaire answers, an event's detail) hold only finite numbers a browser can write
exactly, text without NUL, and little nesting: whatever else arrives is a 422 before anything
is looked at or stored."""

from __future__ import annotations

import math
from datetime import UTC, datetime
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, BaseModel, BeforeValidator, ConfigDict, Field

from backend.study.definitions.device import DeviceInfo

NUL = "\x00"
# the largest integer JavaScript (and a float) holds exactly: nothing a browser sends is larger
MAX_JSON_INTEGER = 2**53 - 1
MAX_JSON_DEPTH = 4  # objects or lists nested in a free-form object (events send flat ones)
# a browser clock's reading, as far as it can be stored and read back in UTC on both databases
CLOCK_YEARS = (1970, 9998)


def refuse_nul(text: str) -> str:
    if NUL in text:
        raise ValueError("must not contain the NUL character (\\u0000)")
    return text


def _check_json_value(value: Any, path: str, depth: int) -> list[tuple[Any, str, int]]:
    """One value of a free-form object; returns the values nested in it, one level deeper."""
    where = f"{path}: " if path else ""
    if isinstance(value, str):
        if NUL in value:
            raise ValueError(f"{where}must not contain the NUL character (\\u0000)")
    elif isinstance(value, bool) or value is None:
        pass
    elif isinstance(value, int):
        if not -MAX_JSON_INTEGER <= value <= MAX_JSON_INTEGER:
            raise ValueError(f"{where}numbers must lie between -{MAX_JSON_INTEGER} and "
                             f"{MAX_JSON_INTEGER}")
    elif isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"{where}numbers must be finite (no NaN or Infinity)")
    elif isinstance(value, dict | list):
        if depth > MAX_JSON_DEPTH:
            raise ValueError(f"{where}at most {MAX_JSON_DEPTH} levels of nesting are accepted")
        items = value.items() if isinstance(value, dict) else enumerate(value)
        nested = []
        for key, item in items:
            inner = f"{path}.{key}" if path else str(key)
            if NUL in inner:
                raise ValueError(f"{where}keys must not contain the NUL character (\\u0000)")
            nested.append((item, inner, depth + 1))
        return nested
    else:  # only reachable from Python callers: JSON has no other types
        raise ValueError(f"{where}a {type(value).__name__} is not a JSON value")
    return []


def refuse_unstorable_json(obj: dict[str, Any]) -> dict[str, Any]:
    """A free-form object as parsed from JSON, walked without recursion (a deeply nested body
    must not exhaust the stack)."""
    pending: list[tuple[Any, str, int]] = [(obj, "", 0)]
    while pending:
        pending.extend(_check_json_value(*pending.pop()))
    return obj


def _text_given(value: Any) -> Any:
    # a datetime is sent as ISO 8601 text; a number would pass as seconds since 1970
    if not isinstance(value, str):
        raise ValueError("must be a date and time as ISO 8601 text")
    return value


def _clock_reading(value: datetime) -> datetime:
    try:
        year = (value.astimezone(UTC) if value.tzinfo is not None else value).year
    except OverflowError:  # an offset that takes it past year 9999
        year = CLOCK_YEARS[1] + 1
    if not CLOCK_YEARS[0] <= year <= CLOCK_YEARS[1]:
        raise ValueError(f"must be a time between the years {CLOCK_YEARS[0]} and "
                         f"{CLOCK_YEARS[1]}")
    return value


# text without NUL; the pattern only documents it (and lets the fuzzer aim at it): the
# validator says what is wrong in words
Text = Annotated[str, AfterValidator(refuse_nul),
                 Field(json_schema_extra={"pattern": "^[^\\x00]*$"})]
JsonObject = Annotated[dict[Text, Any], AfterValidator(refuse_unstorable_json)]
Timestamp = Annotated[datetime, BeforeValidator(_text_given), AfterValidator(_clock_reading),
                      Field(strict=False)]


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)


class EntryRequest(Strict):
    recruitment: dict[Text, Text] = Field(default_factory=dict, max_length=20,
                                          description="e.g. PROLIFIC_PID, STUDY_ID, SESSION_ID")
    entry_key: Text | None = Field(None, min_length=1, max_length=64, description="a pilot or "
                                   "bot link's key, issued on the admin site: marks the "
                                   "participant as a pilot or a bot (none: an ordinary entry)")
    device: DeviceInfo | None = Field(None, description="the browser window and pointers, as "
                                      "the welcome page measures them; checked against the "
                                      "study's device policy (none: not checked)")


class EntryResponse(BaseModel):
    token: str = Field(description="also set as an HttpOnly cookie; send as a Bearer token")
    participant_code: str
    resume_url: str
    resumed: bool = Field(default=False, description="true: an earlier participation with the "
                          "same recruitment id, given back at its current step")
    page: dict[str, Any]


class ConsentRequest(Strict):
    agree: bool


class WithdrawRequest(Strict):
    delete_data: bool = False


class AnswersRequest(Strict):
    answers: JsonObject = Field(max_length=200)


class RankingRequest(Strict):
    ranking: list[Annotated[Text, Field(max_length=64)]] = Field(
        max_length=50, description="the ranking page's robot keys (conditions[].key), best "
        "first; the keys are the participant's own and name no condition")
    confirm_unchanged: bool = Field(default=False, description="true: the participant "
                                    "confirmed the order the page started in")


class ComprehensionResult(BaseModel):
    attempt: int = Field(description="the try just graded, from 1")
    passed: bool
    wrong: list[str] = Field(description="the questions answered wrong")
    next: str = Field(description="advance, retry, or the status the participation ended with")


class EventRequest(Strict):
    kind: Text = Field(max_length=30)
    page: Text | None = Field(None, max_length=60)
    detail: JsonObject = Field(default_factory=dict, max_length=20)
    client_time: Timestamp | None = Field(None, description="ISO 8601, e.g. "
                                          "2024-05-01T12:00:00.000Z")


class ActionRequest(Strict):
    seq: int = Field(ge=1, le=100_000, description="1 for the first proposal of the round, "
                     "then +1; a repeat returns the stored reply")
    action: Literal["move", "detect"]
    direction: Literal["up", "right", "down", "left"]
    client_rt_ms: float | None = Field(None, ge=0, le=86_400_000, allow_inf_nan=False,
                                       description="reaction time measured in the browser")


class PageResponse(BaseModel):
    model_config = ConfigDict(extra="allow")
    kind: str
    status: str
    progress: dict[str, Any]


class TurnView(BaseModel):
    """What the robot did on one turn, with every sentence the participant reads about it (the
    browser shows them as they are). The other keys (the actions, positions, fall, sensor
    reading, goal, step cost and reward) pass through unchanged."""

    model_config = ConfigDict(extra="allow")
    message: str = Field(description="what happened: the move, or the robot's intervention")
    explanation: str | None = Field(None, description="the robot's reason, when it gives one")
    title: str | None = Field(None, description="the message's head line, e.g. 'Sensor result' "
                              "or 'A fall: back to the start'; none for a plain move")
    outcome: str | None = Field(None, description="the result in words: a fall, the sensor's "
                                "reading, the goal, no steps left; none when nothing to add")


class TurnResponse(BaseModel):
    model_config = ConfigDict(extra="allow")
    seq: int
    turn: TurnView
    board: dict[str, Any]


class StudyInfo(BaseModel):
    slug: str
    title: str
    description: str
    estimated_minutes: int
    open: bool


class ErrorBody(BaseModel):
    """Every error the API answers: a stable code, a sentence for people, and details (for a
    422: a list of ``{field, problem}``)."""

    error: str = Field(description="a stable machine-readable code, e.g. invalid_request")
    message: str
    detail: Any = None
