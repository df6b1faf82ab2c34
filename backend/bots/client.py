"""One bot participant over the real HTTP API: enter, then answer each page until completion.

The bot uses only the participant API, as a browser would: it never reads the database. Failed
requests are handled as a careful client does: a network error or a 5xx is retried with the
same body (turns are idempotent by sequence number, so a retried move is never applied twice);
``409 stale_sequence`` resyncs the round from the server; anything else stops the bot and is
recorded as its failure, as is a participation the server ended early ("bot ended
failed_checks": a comprehension check whose tries ran out, failed attention checks).
"""

from __future__ import annotations

import random
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import httpx

from backend.bots.answers import (
    UnknownItemType,
    comprehension_answers,
    random_answers,
    random_ranking,
)
from backend.bots.player import RoundPlayer, http_action
from backend.bots.records import RoundRecord, TurnRecord
from backend.humans.population import HumanFactory

USER_AGENT = "study-bot/1 (python -m backend.bots)"
RETRY_DELAYS_S = (0.2, 0.5, 1.0)  # waits before the 2nd, 3rd and 4th attempt
MAX_PAGES = 500
MAX_RESYNCS = 5  # per round: more means something else is playing this participant
# the recruitment parameters studies usually capture; the server keeps only its study's own
RECRUITMENT_PARAMS = ("PROLIFIC_PID", "STUDY_ID", "SESSION_ID", "id")
# a participation that has ended other than by completing (the server's flow.ENDED)
ENDED_STATUSES = ("declined", "withdrawn", "timed_out", "screened_out", "failed_checks",
                  "excluded")

Json = dict[str, Any]


@dataclass(frozen=True)
class Failure:
    kind: str  # "409 wrong_page", "network ConnectError", "bot round_too_long", ...
    message: str


class BotFailed(Exception):
    def __init__(self, kind: str, message: str) -> None:
        super().__init__(f"{kind}: {message}")
        self.failure = Failure(kind, message)


class ApiError(BotFailed):
    """A refused request, with the server's ``{error, message, detail}``."""

    def __init__(self, status: int, body: Any, *, retried: bool) -> None:
        body = body if isinstance(body, dict) else {}
        self.status = status
        self.code = str(body.get("error") or "no_error_code")
        self.detail = body.get("detail")
        self.retried = retried  # an earlier attempt may have been applied
        super().__init__(f"{status} {self.code}", str(body.get("message") or ""))


@dataclass(frozen=True)
class RequestTiming:
    """One answered request, for a caller's ``on_request`` hook (load tests, crash tests)."""

    method: str
    path: str
    body: Mapping[str, Any] | None
    status: int
    seconds: float  # from sending the answered attempt to its reply
    attempts: int


RequestHook = Callable[[RequestTiming], None]


@dataclass
class BotResult:
    index: int
    population: str
    completed: bool = False
    seconds: float = 0.0
    moves: int = 0
    participant_code: str | None = None
    completion_code: str | None = None
    rounds: list[RoundRecord] = field(default_factory=list)
    failure: Failure | None = None
    entry_wait_s: float = 0.0  # time spent on the holding page (the study was full for now)


class Api:
    """The participant API with retries. ``sleep`` is passed in so tests need not wait.

    ``retry_for_s`` > 0 keeps retrying a failed request (network error or 5xx, same body) until
    that long after its first attempt, not just the few default times: a server restarting
    after a crash is back before the bot gives up. ``on_request`` sees every answered request.
    """

    def __init__(self, url: str, *, timeout_s: float,
                 sleep: Callable[[float], None] = time.sleep, retry_for_s: float = 0.0,
                 on_request: RequestHook | None = None) -> None:
        self.http = httpx.Client(base_url=url.rstrip("/"), timeout=timeout_s,
                                 headers={"User-Agent": USER_AGENT})
        self.sleep = sleep
        self.retry_for_s = retry_for_s
        self.on_request = on_request

    def close(self) -> None:
        self.http.close()

    def sign_in(self, token: str) -> None:
        self.http.headers["Authorization"] = f"Bearer {token}"

    def call(self, method: str, path: str, body: Mapping[str, Any] | None = None) -> Json:
        first = time.monotonic()
        attempt = 0
        while True:
            if attempt:
                self.sleep(RETRY_DELAYS_S[min(attempt, len(RETRY_DELAYS_S)) - 1])
            attempt += 1
            last = (attempt > len(RETRY_DELAYS_S)
                    and time.monotonic() - first >= self.retry_for_s)
            sent = time.perf_counter()
            try:
                response = self.http.request(method, path, json=body)
            except httpx.TransportError as exc:
                if last:
                    raise BotFailed(f"network {type(exc).__name__}",
                                    f"{method} {path}: {exc or 'no answer'}") from None
                continue
            if response.status_code >= 500 and not last and not _told_to_wait(response):
                continue
            if self.on_request is not None:
                self.on_request(RequestTiming(method, path, body, response.status_code,
                                              time.perf_counter() - sent, attempt))
            return _json_of(response, method, path, retried=attempt > 1)


def _check_not_ended(page: Json) -> None:
    """Stop when the server has ended the participation (its page then says how)."""
    status = page.get("status")
    if status in ENDED_STATUSES:
        raise BotFailed(f"bot ended {status}", f"the participation ended ({status}) on the "
                        f"{page.get('kind')} page")


def _told_to_wait(response: httpx.Response) -> bool:
    """A 503 that is the study's holding page (every place taken), not a failure: the caller
    waits as long as the server asks, as a participant's holding page does."""
    if response.status_code != 503:
        return False
    try:
        return bool(response.json().get("error") == "study_busy")
    except (ValueError, AttributeError):
        return False


def _json_of(response: httpx.Response, method: str, path: str, *, retried: bool) -> Json:
    try:
        data = response.json()
    except ValueError:
        data = None
    if response.is_success and isinstance(data, dict):
        return data
    if response.is_success:
        raise BotFailed("bot bad_response", f"{method} {path}: the reply is not a JSON object")
    raise ApiError(response.status_code, data, retried=retried)


class BotParticipant:
    """Plays one participant; ``run`` never raises, it returns what happened."""

    def __init__(self, url: str, study: str, factory: HumanFactory, *, index: int, seed: int,
                 timeout_s: float = 30.0, sleep: Callable[[float], None] = time.sleep,
                 stop: threading.Event | None = None, retry_for_s: float = 0.0,
                 on_request: RequestHook | None = None, entry_key: str = "") -> None:
        self.url, self.study, self.factory = url, study, factory
        self.entry_key = entry_key  # an admin-issued bot link key: flags the bot in the data
        self.index, self.seed = index, seed
        self.timeout_s, self.sleep = timeout_s, sleep
        self.retry_for_s, self.on_request = retry_for_s, on_request
        self.stop = stop or threading.Event()
        # separate streams: a change in one round's length never shifts the answers drawn
        # later, so two runs differ only where the server answered differently
        self.answer_rng = random.Random(f"bots:{seed}:{index}:answers")
        self.result = BotResult(index=index, population=factory.label)
        # the comprehension check: the last try's answers, and every value given per question
        self.check_answers: dict[str, Any] = {}
        self.check_tried: dict[str, set[str]] = {}

    @property
    def bot_id(self) -> str:
        return f"bot-{self.seed}-{self.index}"

    def run(self) -> BotResult:
        started = time.monotonic()
        api = Api(self.url, timeout_s=self.timeout_s, sleep=self.sleep,
                  retry_for_s=self.retry_for_s, on_request=self.on_request)
        try:
            self._walk(api)
        except BotFailed as failed:
            self.result.failure = failed.failure
        except UnknownItemType as exc:
            self.result.failure = Failure("bot unknown_item_type", str(exc))
        except (KeyError, TypeError, ValueError) as exc:  # a reply of an unexpected shape
            self.result.failure = Failure("bot bad_response", f"{type(exc).__name__}: {exc}")
        finally:
            api.close()
            self.result.seconds = time.monotonic() - started
        return self.result

    # --- pages ---------------------------------------------------------------------------
    def _enter(self, api: Api, recruitment: dict[str, str]) -> Json:
        """Join the study, waiting on the holding page (as long as the server asks each
        time, as a participant's page does) while every place is taken."""
        waited_from = time.monotonic()
        while True:
            try:
                entry = api.call("POST", f"/api/v1/studies/{self.study}/participants",
                                 {"recruitment": recruitment,
                                  **({"entry_key": self.entry_key} if self.entry_key else {})})
            except ApiError as error:
                if error.code != "study_busy":
                    raise
                self._check_stop()
                detail = error.detail if isinstance(error.detail, dict) else {}
                api.sleep(float(detail.get("retry_after_s", 15)))
                self.result.entry_wait_s = time.monotonic() - waited_from
                continue
            return entry

    def _walk(self, api: Api) -> None:
        recruitment = dict.fromkeys(RECRUITMENT_PARAMS, self.bot_id)
        recruitment["STUDY_ID"] = "bots"
        entry = self._enter(api, recruitment)
        api.sign_in(str(entry["token"]))
        self.result.participant_code = str(entry["participant_code"])
        page: Json = entry["page"]
        for _ in range(MAX_PAGES):
            self._check_stop()
            _check_not_ended(page)
            if page["kind"] == "complete":
                self.result.completion_code = page.get("completion_code")
                self.result.completed = True
                return
            try:
                page = self._answer(api, page)
            except ApiError as error:
                if error.code != "participation_ended":
                    raise
                detail = error.detail if isinstance(error.detail, dict) else {}
                status = detail.get("status") or "participation_ended"
                raise BotFailed(f"bot ended {status}", "the server ended this participation "
                                f"({error.failure.message})") from None
        raise BotFailed("bot too_many_pages", f"not complete after {MAX_PAGES} pages")

    def _answer(self, api: Api, page: Json) -> Json:
        kind = page["kind"]
        if kind == "consent":
            return self._submit(api, "/api/v1/me/consent", {"agree": True})
        if kind == "questionnaire":
            instrument = page["instrument"]
            answers = random_answers(instrument, self.answer_rng)
            return self._submit(api, f"/api/v1/me/questionnaires/{instrument['id']}",
                                {"answers": answers})
        if kind in ("instructions", "transition", "debrief"):
            return self._submit(api, "/api/v1/me/continue", None)
        if kind == "comprehension":
            return self._comprehension(api, page)
        if kind == "round":
            self._play_round(api, page)
            return self._submit(api, "/api/v1/me/continue", None)
        if kind == "ranking":
            robots = page["conditions"]  # labels and opaque keys: the page names no condition
            ranking = random_ranking(robots, self.answer_rng)
            # the list starts in the participant's own order: keeping it must be confirmed
            unchanged = ranking == [str(robot["key"]) for robot in robots]
            return self._submit(api, "/api/v1/me/ranking",
                                {"ranking": ranking, "confirm_unchanged": unchanged})
        raise BotFailed("bot unknown_page", f"the bots do not know the page kind {kind!r}")

    def _comprehension(self, api: Api, page: Json) -> Json:
        """One try of the comprehension check (the page does not carry the right answers):
        after a wrong try, the right answers again and untried options for the wrong ones.
        The reply is the try's result and the next page (the check again, or an ended
        participation when the tries are used up)."""
        wrong = set(page.get("wrong") or ()) if int(page.get("attempt") or 1) > 1 else set()
        answers = comprehension_answers(page["instrument"], self.check_answers, wrong,
                                        self.check_tried, self.answer_rng)
        self.check_answers = answers
        reply = self._submit(api, "/api/v1/me/comprehension", {"answers": answers})
        # a retried try that was applied comes back as the current page (from _submit)
        return reply["page"] if "result" in reply else reply

    def _check_stop(self) -> None:
        if self.stop.is_set():
            raise BotFailed("bot interrupted", "the run was stopped before this bot finished")

    @staticmethod
    def _submit(api: Api, path: str, body: Mapping[str, Any] | None) -> Json:
        try:
            return api.call("POST", path, body)
        except ApiError as error:
            # the lost first attempt was applied and moved the participant on: carry on
            # from wherever the server says they are. A "continue" after a round that was
            # applied lands on the next round, which is not finished: round_not_finished
            # then says the same (seen in the kill -9 test)
            if error.retried and error.code in ("wrong_page", "round_not_finished"):
                return api.call("GET", "/api/v1/me")
            raise

    # --- rounds --------------------------------------------------------------------------
    def _play_round(self, api: Api, page: Json) -> None:
        board: Json = page["board"]
        rounds_so_far = len(self.result.rounds)
        rng = random.Random(f"bots:{self.seed}:{self.index}:round:{rounds_so_far}")
        player = RoundPlayer(self.factory, board, rng)
        path = f"/api/v1/rounds/{board['round_id']}"
        seq = int(board["next_seq"])
        # every turn uses at least one step unless interruptions are free; this bounds a
        # round that never ends without limiting any real one
        limit = 10 * int(board["max_steps"]) + 100
        moves = resyncs = 0
        turns: list[TurnRecord] = []
        while not board["done"]:
            self._check_stop()
            if moves >= limit:
                raise BotFailed("bot round_too_long", f"{path} not over after {moves} moves")
            thinking = time.monotonic()
            action = player.choose(board)
            body = {"seq": seq, **http_action(action),
                    "client_rt_ms": round((time.monotonic() - thinking) * 1000.0, 3)}
            try:
                reply = api.call("POST", f"{path}/actions", body)
            except ApiError as error:
                if error.code != "stale_sequence" or resyncs >= MAX_RESYNCS:
                    raise
                resyncs += 1
                board = api.call("GET", path)
                seq = int(board["next_seq"])
                player.forget_last_turn()
                continue
            player.observe(reply["turn"])
            turns.append(TurnRecord.from_reply(reply["turn"]))
            board = reply["board"]
            seq += 1
            moves += 1
        self.result.moves += moves
        final = board.get("summary") or board
        self.result.rounds.append(RoundRecord(
            kind=str(page.get("round_kind") or board["kind"]),
            condition_label=str(page.get("condition_label") or ""),
            score=float(final["score"]), steps_used=int(final["steps_used"]),
            falls=int(final["falls"]), detections=int(final["detections"]),
            reached_goal=bool(final["reached_goal"]), moves=moves, turns=tuple(turns)))
