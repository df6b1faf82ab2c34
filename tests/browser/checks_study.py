"""A test-only study with every page between the rounds: a comprehension check (its own
instrument in the study folder's instruments/), transitions before the practice and the main
rounds and before each new robot, robots with and without a colour, the ranking and a
debriefing; and a participant walked over the HTTP API to any page of it, whom a browser
then takes over through the resume link (the session cookie)."""

from __future__ import annotations

import json
import shutil
import sqlite3
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import httpx
from playwright.sync_api import Page

from tests.api.walker import play_round, valid_answers
from tests.live_server import ROOT, LiveServer, free_port, serve

CHECKS = """
slug: checks
title: "Checks study"
description: "A comprehension check, transitions, three robots and a debriefing."
estimated_minutes: 4
recruitment: {params: [PROLIFIC_PID], participant_id_param: PROLIFIC_PID, platform: prolific}
completion: {code: "CHECKS1", redirect_url: null}
consent: {text: "A test study."}
rules: {max_steps: 50, sensor_limit: 3}
conditions:
  - {id: alpha, label: "Robot A", colour: "#d55e00", policy: heuristic, style: interrupt_explain}
  - {id: beta, label: "Robot B", colour: "#009e73", policy: heuristic, style: take_control_explain}
  - {id: gamma, label: "Robot C", policy: no_assist}
rounds_per_condition: 1
counterbalance: latin_square
maps: {pool: [SMALL3, SMALL4, SMALL1], assignment: fixed}
practice:
  - map: SMALL2
    condition: {id: practice_robot, label: "Practice robot", policy: no_assist}
questionnaires: {post_round: [trust], post_study_ranking: true}
comprehension: {instrument: my_check, max_attempts: 2, on_fail: failed_checks}
transitions:
  before_practice: {title: "First, a practice round", text: "This round does not count."}
  before_main: {title: "Now the real rounds", text: "From now on every round counts."}
  new_robot: {title: "A new robot", text: "You will now work with {robot}."}
debrief:
  title: "What this study was about"
  text: |
    The robots were <b>programmed</b> to step in differently.

    Thank you for taking part. Questions? Write to the study team.
attention_checks:
  items:
    - {id: attn_1, instrument: trust, round: 1, position: 2, answer: 4,
       text: "Please choose Agree."}
  fail_after: 2
  on_fail: flag
outcomes:
  failed_checks: {code: FAILCODE}
"""

MY_CHECK = """
id: my_check
title: "A few questions about the game"
instructions: "Choose the right answer to each question."
items:
  - id: fall
    type: single_choice
    text: "What happens when the robot steps onto slippery ice?"
    options:
      - {value: nothing, label: "Nothing: it moves on"}
      - {value: fall, label: "It falls and goes back to the start"}
      - {value: goal, label: "It reaches the goal"}
    correct: fall
    instructions: ice
  - id: sensor
    type: single_choice
    text: "What does the sensor tell you?"
    options:
      - {value: certain, label: "For sure whether the cell next to you is slippery"}
      - {value: guess, label: "A guess about a cell far away"}
    correct: certain
    instructions: sensor
"""
RIGHT = {"fall": "fall", "sensor": "certain"}
WRONG = {"fall": "nothing", "sensor": "guess"}
ROBOTS = {"alpha": ("Robot A", "#d55e00"), "beta": ("Robot B", "#009e73"),
          "gamma": ("Robot C", None)}
NEUTRAL = "rgb(138, 146, 156)"  # app.css: a robot without a colour


def study_folder(destination: Path) -> Path:
    """Only this study and the instruments it uses (the shipped studies may be mid-edit)."""
    instruments = destination / "instruments"
    instruments.mkdir(parents=True)
    shutil.copy(ROOT / "study_config" / "instruments" / "trust.yaml", instruments)
    (instruments / "my_check.yaml").write_text(MY_CHECK)
    (destination / "checks.yaml").write_text(CHECKS)
    return destination


@contextmanager
def checks_server(folder: Path) -> Iterator[LiveServer]:
    with serve(folder, study_folder(folder / "studies"), port=free_port(),
               planner_workers=1) as server:
        yield server


def rows(server: LiveServer, sql: str, *args: Any) -> list[sqlite3.Row]:
    with sqlite3.connect(f"file:{server.database}?mode=ro", uri=True) as db:
        db.row_factory = sqlite3.Row
        return db.execute(sql, args).fetchall()


def wait_for(check: Callable[[], Any], timeout_s: float = 10.0) -> Any:
    """Until ``check()`` is truthy (the browser's reports arrive on their own time)."""
    deadline = time.monotonic() + timeout_s
    while True:
        result = check()
        if result or time.monotonic() > deadline:
            return result
        time.sleep(0.2)


class Walker:
    """One participant over the HTTP API: ``until`` answers pages until one matches."""

    def __init__(self, server: LiveServer, pid: str) -> None:
        self.http = httpx.Client(base_url=server.url, timeout=30)
        entry = self.http.post("/api/v1/studies/checks/participants",
                               json={"recruitment": {"PROLIFIC_PID": pid}})
        assert entry.status_code in (200, 201), entry.text  # 200: the same person again
        body = entry.json()
        self.resume_url = str(body["resume_url"])
        self.headers = {"Authorization": f"Bearer {body['token']}"}
        self.page: dict[str, Any] = body["page"]

    def close(self) -> None:
        self.http.close()

    def refresh(self) -> dict[str, Any]:
        reply = self.http.get("/api/v1/me", headers=self.headers)
        assert reply.status_code == 200, reply.text
        self.page = reply.json()
        return self.page

    def post(self, path: str, body: dict[str, Any] | None = None) -> dict[str, Any]:
        reply = self.http.post(path, json=body, headers=self.headers)
        assert reply.status_code == 200, reply.text
        data: dict[str, Any] = reply.json()
        return data

    def play(self) -> None:
        """Play the current round to its end (without leaving its page)."""
        board = self.http.get(f"/api/v1/rounds/{self.page['board']['round_id']}",
                              headers=self.headers).json()
        if not board["done"]:
            play_round(self.http, {**self.page, "board": board}, self.headers)  # type: ignore[arg-type]

    def step(self) -> None:
        page, kind = self.page, self.page["kind"]
        if kind == "consent":
            self.page = self.post("/api/v1/me/consent", {"agree": True})
        elif kind == "questionnaire":
            self.page = self.post(f"/api/v1/me/questionnaires/{page['instrument']['id']}",
                                  {"answers": valid_answers(page["instrument"])})
        elif kind == "comprehension":
            self.page = self.post("/api/v1/me/comprehension", {"answers": RIGHT})["page"]
        elif kind == "round":
            self.play()
            self.page = self.post("/api/v1/me/continue")
        elif kind == "ranking":
            keys = [robot["key"] for robot in page["conditions"]]
            self.page = self.post("/api/v1/me/ranking", {"ranking": keys[::-1]})
        elif kind in ("instructions", "transition", "debrief"):
            self.page = self.post("/api/v1/me/continue")
        else:
            raise AssertionError(f"cannot answer a {kind} page")

    def until(self, wanted: Callable[[dict[str, Any]], bool]) -> dict[str, Any]:
        for _ in range(60):
            if wanted(self.page):
                return self.page
            self.step()
        raise AssertionError(f"never reached the page; at {self.page['kind']}")


def take_over(page: Page, server: LiveServer, walker: Walker) -> None:
    """The browser continues as the walker's participant: from the study's welcome page (as
    a participant's history begins) through the resume link, which sets the session cookie
    and lands on the current step."""
    page.goto(f"{server.url}/study/checks")
    page.goto(walker.resume_url)
    page.wait_for_selector("body[data-page]")


def plan_of(server: LiveServer, pid: str) -> list[dict[str, Any]]:
    (row,) = rows(server, "SELECT plan FROM participants WHERE external_id = ?", pid)
    plan: list[dict[str, Any]] = json.loads(row["plan"])
    return plan
