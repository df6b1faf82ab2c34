"""One screenshot of every participant page type of the shipped demo study, at a laptop's
1366 x 768 and a phone's 390 x 844 (Playwright's emulation: is_mobile, has_touch), for review:
``artifacts/screenshots/pages-<size>/NN-<kind>.png`` (what a participant sees first) and
``NN-<kind>-full.png`` for pages longer than the window. Every page shown is also checked: no
sideways scrolling, its heading visible, no placeholder left in its text; in the demo round
the board and the robot's message are in the window together after the robot steps in."""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml
from playwright.sync_api import Browser, BrowserContext, Page, expect

from tests.api.walker import greedy_move
from tests.browser.checks_study import plan_of
from tests.browser.conftest import ROOT
from tests.browser.flow_driver import board_of, next_page, page_kind, wait_for_turn
from tests.browser.test_device import LAPTOP, PHONE, _away_move, _in_viewport
from tests.browser.test_participant import _answer_comprehension, _rank, answer_page
from tests.live_server import LiveServer

DEMO = yaml.safe_load((ROOT / "study_config" / "demo.yaml").read_text())
LABELS = {c["id"]: c["label"] for c in DEMO["conditions"]}
DEMO_ROBOT = DEMO["demo"]["condition"]["label"]
TRIES = DEMO["comprehension"]["max_attempts"]
PLACEHOLDER = re.compile(r"\{\w+\}")  # a {robot} or {completion_code} left in the text

# each page shot: its file name and the heading a participant must see on it
HEADINGS = {
    "welcome": "#welcome-title", "consent": "#consent-title",
    "questionnaire": "#instrument-title", "instructions": "#instructions-title",
    "comprehension": "#instrument-title", "transition": "#transition-title",
    "round": "#board", "round-summary": "#summary-title", "ranking": "#ranking-title",
    "ranking-dialog": "#unchanged-title", "debrief": "#debrief-title",
    "complete": "#complete-title", "withdraw": "#withdraw-title", "end": "#end-title",
}
FILES = ["welcome", "consent", "questionnaire", "instructions", "comprehension",
         "comprehension-retry", "transition-demo", "round", "round-summary",
         "transition-main-robot", "questionnaire-robot", "ranking", "ranking-dialog",
         "debrief", "complete", "withdraw", "end-withdrew", "end-declined",
         "end-failed-checks"]
SIZES = {"1366x768": LAPTOP, "390x844": PHONE}


class Shots:
    """Checks the page in the window, then saves it as ``NN-<name>.png`` (and ``-full``)."""

    def __init__(self, folder: Path) -> None:
        folder.mkdir(parents=True, exist_ok=True)
        for old in folder.glob("*.png"):
            old.unlink()
        self.folder = folder
        self.written: list[str] = []

    def take(self, page: Page, name: str, heading: str) -> None:
        overflow = page.evaluate("() => document.documentElement.scrollWidth - window.innerWidth")
        assert overflow <= 0, f"{name} scrolls sideways by {overflow}px"
        expect(page.locator(HEADINGS[heading])).to_be_visible()
        text = page.inner_text("body")
        assert not PLACEHOLDER.search(text), (name, PLACEHOLDER.findall(text))
        stem = f"{FILES.index(name) + 1:02d}-{name}"
        page.screenshot(path=str(self.folder / f"{stem}.png"), full_page=False)
        self.written.append(f"{stem}.png")
        if page.evaluate("() => document.documentElement.scrollHeight > window.innerHeight"):
            page.screenshot(path=str(self.folder / f"{stem}-full.png"), full_page=True)
            self.written.append(f"{stem}-full.png")


def _arrive(page: Page, server: LiveServer, pid: str) -> None:
    page.goto(f"{server.url}/study/demo?PROLIFIC_PID={pid}&STUDY_ID=s1&SESSION_ID=x")
    page.wait_for_selector("body[data-page='welcome']")


def _on(page: Page, kind: str) -> None:
    page.wait_for_load_state("load")
    assert page_kind(page) == kind


def _go(page: Page, kind: str | None = None) -> str:
    """Answer the current page (not a round) as a careful participant; the next page's kind."""
    with next_page(page):
        answer_page(page, "mouse", kind or page_kind(page))
    page.wait_for_load_state("load")
    return page_kind(page)


def _finish_round(page: Page) -> None:
    """Play the rest of the round over the HTTP API with the browser's session (the browser
    plays a whole round in tests/browser/test_participant.py; here only its pages matter),
    then reload: the finished round's page shows its summary."""
    board = board_of(page)
    origin = page.evaluate("location.origin")
    for _ in range(200):
        if board["done"]:
            break
        reply = page.request.post(
            f"{origin}/api/v1/rounds/{board['round_id']}/actions",
            data={"seq": board["next_seq"], "action": "move",
                  "direction": greedy_move(board)[1], "client_rt_ms": 420.0})
        assert reply.ok, reply.text()
        board = reply.json()["board"]
    assert board["done"]
    page.reload()
    expect(page.locator("#round-summary")).to_be_visible()


def _until(page: Page, kind: str) -> None:
    for _ in range(12):
        if page_kind(page) == kind:
            return
        if page_kind(page) == "round":
            _finish_round(page)
        _go(page)
    raise AssertionError(f"never reached {kind}; at {page_kind(page)}")


def _demo_round(page: Page, shots: Shots) -> None:
    """Walk on until a move away from the goal is possible, make it: the demo robot stops
    it (or it does not); the board and the robot's message must then be in view together."""
    page.wait_for_selector("body[data-ready='1']")
    expect(page.locator("#hud-robot-label")).to_have_text(DEMO_ROBOT)
    stepped_in = False
    for _ in range(10):  # away from the goal where possible, until the robot steps in
        board = board_of(page)
        if board["done"]:
            break
        before = board["next_seq"]
        page.click(f"[data-move='{_away_move(board) or greedy_move(board)[1]}']")
        wait_for_turn(page, before)
        action = page.get_attribute("#robot-message", "data-robot-action") or ""
        stepped_in = action.startswith(("interrupt", "take_control"))
        if stepped_in:
            break
    if stepped_in:
        expect(page.locator("#robot-explanation")).to_be_visible()
        _in_viewport(page, "#board")
        _in_viewport(page, "#robot-message")
    shots.take(page, "round", "round")
    _finish_round(page)
    page.wait_for_timeout(800)  # let the summary finish fading in
    shots.take(page, "round-summary", "round-summary")


def _main_robots(server: LiveServer, pid: str) -> list[str]:
    return [LABELS[p["condition"]] for p in plan_of(server, pid)
            if p["kind"] == "round" and p["round_kind"] == "main"]


def _whole_study(page: Page, server: LiveServer, shots: Shots, pid: str) -> None:
    _arrive(page, server, pid)
    shots.take(page, "welcome", "welcome")
    with next_page(page):
        page.click("#start")
    _on(page, "consent")
    shots.take(page, "consent", "consent")
    assert _go(page) == "questionnaire"
    shots.take(page, "questionnaire", "questionnaire")
    assert _go(page) == "instructions"
    shots.take(page, "instructions", "instructions")
    assert _go(page) == "comprehension"
    expect(page.locator("#attempt-info")).to_contain_text(f"Try 1 of {TRIES}.")
    shots.take(page, "comprehension", "comprehension")
    with next_page(page):
        _answer_comprehension(page, "mouse", wrong=1)
    _on(page, "comprehension")
    expect(page.locator("#review")).to_be_visible()
    expect(page.locator("#review-wrong li")).to_have_count(1)
    shots.take(page, "comprehension-retry", "comprehension")
    assert _go(page) == "transition"
    shots.take(page, "transition-demo", "transition")
    assert _go(page) == "round"
    _demo_round(page, shots)
    robots = _main_robots(server, pid)
    _go(page, "round")
    _until(page, "transition")  # before the practice round
    _go(page)
    _until(page, "transition")  # before the main rounds, introducing the first robot
    expect(page.locator("#robot-name")).to_have_text(robots[0])
    shots.take(page, "transition-main-robot", "transition")
    _until(page, "questionnaire")
    expect(page.locator("#about-robot")).to_contain_text(robots[0])
    shots.take(page, "questionnaire-robot", "questionnaire")
    _until(page, "ranking")
    expect(page.locator("#ranking [data-key]")).to_have_count(len(robots))
    shots.take(page, "ranking", "ranking")
    page.click("#submit")  # untouched: the page asks first
    expect(page.locator("#unchanged-dialog")).to_be_visible()
    shots.take(page, "ranking-dialog", "ranking-dialog")
    page.click("#unchanged-no")
    expect(page.locator("#unchanged-dialog")).to_be_hidden()
    with next_page(page):
        _rank(page, "mouse", keep_order=True)
    _on(page, "debrief")
    shots.take(page, "debrief", "debrief")
    assert _go(page) == "complete"
    expect(page.locator("#completion-code")).to_have_text(DEMO["completion"]["code"])
    shots.take(page, "complete", "complete")


def _withdraws(page: Page, server: LiveServer, shots: Shots, pid: str) -> None:
    _arrive(page, server, pid)
    with next_page(page):
        page.click("#start")
    _go(page, "consent")
    _on(page, "questionnaire")
    with next_page(page):
        page.click("#withdraw-link")  # the footer's "Stop and withdraw"
    _on(page, "withdraw")
    shots.take(page, "withdraw", "withdraw")
    page.check("input[name='choice'][value='keep']")
    with next_page(page):
        page.click("#withdraw-confirm")
    _on(page, "end")
    expect(page.locator("[data-outcome]")).to_have_attribute("data-outcome", "withdrew")
    shots.take(page, "end-withdrew", "end")


def _declines(page: Page, server: LiveServer, shots: Shots, pid: str) -> None:
    _arrive(page, server, pid)
    with next_page(page):
        page.click("#start")
    _on(page, "consent")
    page.click("#decline")
    with next_page(page):
        page.click("#decline-confirm")
    _on(page, "end")
    expect(page.locator("[data-outcome]")).to_have_attribute("data-outcome", "declined")
    shots.take(page, "end-declined", "end")


def _fails_the_check(page: Page, server: LiveServer, shots: Shots, pid: str) -> None:
    _arrive(page, server, pid)
    with next_page(page):
        page.click("#start")
    _until(page, "comprehension")
    for _ in range(TRIES):
        _on(page, "comprehension")
        with next_page(page):
            _answer_comprehension(page, "mouse", wrong=page.locator(".q-item").count())
    _on(page, "end")
    expect(page.locator("[data-outcome]")).to_have_attribute("data-outcome", "failed_checks")
    shots.take(page, "end-failed-checks", "end")


@pytest.fixture
def context(browser: Browser, request: pytest.FixtureRequest) -> Iterator[BrowserContext]:
    options: dict[str, Any] = SIZES[request.param]
    made = browser.new_context(**options)
    yield made
    made.close()


@pytest.mark.parametrize("context", list(SIZES), indirect=True)
def test_every_participant_page_fits_the_window_and_is_screenshotted(
        context: BrowserContext, live_server: LiveServer, shots: Path) -> None:
    page = context.new_page()
    size = page.viewport_size
    assert size is not None
    name = f"{size['width']}x{size['height']}"
    taken = Shots(shots / f"pages-{name}")
    _whole_study(page, live_server, taken, f"shots-{name}")
    for walk in (_withdraws, _declines, _fails_the_check):  # each a participant of its own
        context.clear_cookies()
        walk(page, live_server, taken, f"shots-{name}-{walk.__name__.strip('_')}")
    assert [f for f in taken.written if not f.endswith("-full.png")] == [
        f"{n:02d}-{f}.png" for n, f in enumerate(FILES, start=1)]
