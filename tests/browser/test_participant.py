"""A participant in a real browser (Chromium via Playwright) against the real server."""

from __future__ import annotations

import sqlite3
from pathlib import Path
from typing import Any

import pytest
from playwright.sync_api import Page, Route, expect

from tests.api.walker import distances_to_goal, greedy_move, right_answers
from tests.browser.conftest import LiveServer
from tests.browser.flow_driver import (
    ARROWS,
    Mode,
    board_of,
    next_page,
    page_kind,
    play_round,
    press,
    tab_to,
    wait_for_turn,
)


def _choose(page: Page, mode: Mode, name: str, value: str) -> None:
    """Select the radio ``value`` of the group ``name``: clicked, or reached with Tab and
    picked with Space and the arrow keys."""
    selector = f"input[name='{name}'][value='{value}']"
    if mode == "keyboard":
        tab_to(page, f"input[name='{name}']")
        page.keyboard.press("Space")  # selects the focused radio
        for _ in range(20):
            if page.is_checked(selector):
                break
            page.keyboard.press("ArrowRight")
    else:
        page.click(selector)
    assert page.is_checked(selector)


def _page_data(page: Page) -> dict[str, Any]:
    data: dict[str, Any] = page.evaluate(
        "() => JSON.parse(document.getElementById('page-data').textContent)")
    return data


def _fill_questionnaire(page: Page, mode: Mode) -> None:
    """Answer every item validly: the highest scale point, the first option, 30 for numbers."""
    items: list[dict[str, Any]] = _page_data(page)["instrument"]["items"]
    for item in items:
        name, kind = item["id"], item["type"]
        if kind in ("likert", "semantic_differential", "single_choice"):
            value = (str(item["points"]) if kind != "single_choice"
                     else str(item["options"][0]["value"]))
            _choose(page, mode, name, value)
        elif kind == "number":
            if mode == "keyboard":
                tab_to(page, f"input[name='{name}']")
                page.keyboard.type("30")
            else:
                page.click(f"input[name='{name}']")
                page.keyboard.type("30")  # typing a number needs keys even for a mouse user
    press(page, mode, "#submit")


def comprehension_answers(page: Page, wrong: int = 0) -> dict[str, str]:
    """The right answers to the comprehension check on the page (from the instrument's file,
    as tests/api/walker.py::right_answers reads them: the page does not carry them), with the
    first ``wrong`` questions answered wrongly instead."""
    instrument = _page_data(page)["instrument"]
    right = right_answers(instrument)
    answers: dict[str, str] = {}
    for number, item in enumerate(instrument["items"]):
        correct = str(right[item["id"]])
        if number < wrong:
            correct = next(str(o["value"]) for o in item["options"]
                           if str(o["value"]) != correct)
        answers[item["id"]] = correct
    return answers


def _answer_comprehension(page: Page, mode: Mode, wrong: int = 0) -> None:
    """Answer the check (right, but for the first ``wrong`` questions) and send it; a retry
    page keeps the right answers of the last try checked, which are left as they are."""
    for name, value in comprehension_answers(page, wrong).items():
        if not page.is_checked(f"input[name='{name}'][value='{value}']"):
            _choose(page, mode, name, value)
    press(page, mode, "#submit")


def _rank(page: Page, mode: Mode, keep_order: bool = False) -> None:
    """Move the first robot to the bottom and send the list; with ``keep_order`` send the
    list untouched, which first asks in a dialog (answered "Yes, submit it")."""
    rows = page.locator("#ranking [data-key]")
    if keep_order:
        press(page, mode, "#submit")
        confirm_unchanged(page, mode)
        return
    first = rows.nth(0).get_attribute("data-key")
    last_index = rows.count() - 1
    if mode == "keyboard":
        press(page, "keyboard", f"[data-key='{first}'] [data-move='down']")
    else:  # drag the first robot below the last
        rows.nth(0).drag_to(rows.nth(last_index))
    expect(rows.nth(0)).not_to_have_attribute("data-key", str(first))
    press(page, mode, "#submit")
    expect(page.locator("#unchanged-dialog")).to_be_hidden()  # a changed list is not asked about


def confirm_unchanged(page: Page, mode: Mode) -> None:
    """The dialog an untouched ranking opens: "Yes, submit it"."""
    dialog = page.locator("#unchanged-dialog")
    expect(dialog).to_be_visible()
    expect(page.locator("#unchanged-no")).to_be_focused()
    press(page, mode, "#unchanged-yes")


def answer_page(page: Page, mode: Mode, kind: str) -> None:
    """Answer one page that is not a round as a careful participant does (call it inside
    ``with next_page(page)``)."""
    if kind == "consent":
        press(page, mode, "#agree")
    elif kind == "questionnaire":
        _fill_questionnaire(page, mode)
    elif kind == "comprehension":
        _answer_comprehension(page, mode)
    elif kind in ("instructions", "transition", "debrief", "round"):
        press(page, mode, "#continue")
    elif kind == "ranking":
        _rank(page, mode)
    else:
        raise AssertionError(f"unexpected page {kind}")


def complete_study(page: Page, server: LiveServer, mode: Mode, shots: Path | None,
                   slug: str = "demo", pid: str = "p") -> dict[str, int]:
    """Walk the whole study in the browser; returns how many pages of each kind were seen."""
    page.goto(f"{server.url}/study/{slug}?PROLIFIC_PID={pid}&STUDY_ID=s1&SESSION_ID=x")
    if shots is not None:
        page.screenshot(path=str(shots / "welcome.png"))
    with next_page(page):
        press(page, mode, "#start")
    seen: dict[str, int] = {}
    for _ in range(40):
        page.wait_for_load_state("load")
        kind = page_kind(page)
        seen[kind] = seen.get(kind, 0) + 1
        label = f"{kind}-{seen[kind]}"
        if shots is not None and kind != "round":
            page.screenshot(path=str(shots / f"{label}.png"), full_page=True)
        if kind == "complete":
            return seen
        if kind == "round":
            play_round(page, mode, shots, label)
        with next_page(page):
            answer_page(page, mode, kind)
    raise AssertionError("the study did not complete")


def _steps(server: LiveServer) -> list[tuple[int, int, int]]:
    with sqlite3.connect(server.database) as db:
        return list(db.execute("SELECT round_id, seq, steps_after FROM steps ORDER BY id"))


def _participant(server: LiveServer, external_id: str) -> tuple[str, int, int, int]:
    """(status, rounds, finished rounds, steps) of one participant, read from the database."""
    with sqlite3.connect(server.database) as db:
        status, pid = db.execute("SELECT status, id FROM participants WHERE external_id = ?",
                                 (external_id,)).fetchone()
        rounds, finished = db.execute(
            "SELECT COUNT(*), SUM(status = 'finished') FROM rounds WHERE participant_id = ?",
            (pid,)).fetchone()
        steps = db.execute("SELECT COUNT(*) FROM steps s JOIN rounds r ON r.id = s.round_id"
                           " WHERE r.participant_id = ?", (pid,)).fetchone()[0]
    return str(status), int(rounds), int(finished or 0), int(steps)


@pytest.mark.parametrize("mode", ["keyboard", "mouse"])
def test_a_participant_completes_the_demo_with_only_one_input_device(
        page: Page, live_server: LiveServer, shots: Path, mode: Mode) -> None:
    # the keyboard walk also saves a screenshot of every page type for review
    seen = complete_study(page, live_server, mode, shots if mode == "keyboard" else None,
                          pid=f"walk-{mode}")
    assert {"consent", "questionnaire", "instructions", "comprehension", "transition",
            "round", "ranking", "debrief", "complete"} <= set(seen)
    assert seen["comprehension"] == 1  # answered right at the first try
    expect(page.locator("#completion-code")).to_have_text("DEMO2024")
    status, rounds, finished, steps = _participant(live_server, f"walk-{mode}")
    assert status == "completed"
    assert rounds == finished == seen["round"]
    assert steps >= rounds  # every round took at least one logged step


@pytest.mark.parametrize("size", [(1024, 768), (1920, 1080)])
def test_pages_fit_small_and_large_screens(
        page: Page, live_server: LiveServer, shots: Path, size: tuple[int, int]) -> None:
    width, height = size
    page.set_viewport_size({"width": width, "height": height})
    _into_first_round(page, live_server, f"screen-{width}")
    overflow = page.evaluate("() => document.documentElement.scrollWidth - window.innerWidth")
    assert overflow <= 0, f"the round page scrolls sideways by {overflow}px at {width}x{height}"
    board = page.locator("#board").bounding_box()
    assert board is not None and board["width"] >= 240
    assert board["x"] >= 0 and board["x"] + board["width"] <= width
    assert board["y"] + board["height"] <= height, "the board must fit without scrolling"
    for control in ("[data-move='up']", "#sensor-toggle"):
        expect(page.locator(control)).to_be_in_viewport()
    page.screenshot(path=str(shots / f"round-{width}x{height}.png"))


def _into_first_round(page: Page, server: LiveServer, pid: str) -> None:
    page.goto(f"{server.url}/study/demo?PROLIFIC_PID={pid}")
    with next_page(page):
        page.click("#start")
    for _ in range(10):
        page.wait_for_load_state("load")
        kind = page_kind(page)
        if kind == "round":
            page.wait_for_selector("body[data-ready='1']")
            return
        with next_page(page):
            answer_page(page, "mouse", kind)
    raise AssertionError("no round reached")


def _move_once(page: Page, direction: str) -> None:
    before = board_of(page)["next_seq"]
    page.keyboard.press(ARROWS[direction])
    wait_for_turn(page, before)


def _legal_move(board: dict[str, Any]) -> str:
    return greedy_move(board)[1]


def test_a_reload_mid_round_restores_the_same_board(
        page: Page, live_server: LiveServer) -> None:
    _into_first_round(page, live_server, "reload-1")
    for _ in range(2):
        _move_once(page, _legal_move(board_of(page)))
    position = page.get_attribute("#board", "data-position")
    steps = page.inner_text("#hud-steps")
    board = board_of(page)
    page.reload()
    page.wait_for_selector("body[data-ready='1']")
    assert page.get_attribute("#board", "data-position") == position
    assert page.inner_text("#hud-steps") == steps
    assert board_of(page) == board


def test_a_network_failure_during_a_move_logs_exactly_one_step(
        page: Page, live_server: LiveServer) -> None:
    _into_first_round(page, live_server, "network-1")
    board = board_of(page)
    calls: list[str] = []

    def flaky(route: Route) -> None:
        calls.append(route.request.post_data or "")
        if len(calls) == 1:
            route.fetch()  # the server applies the move ...
            route.abort("connectionreset")  # ... but the reply never arrives
        else:
            route.continue_()

    page.route("**/api/v1/rounds/*/actions", flaky)
    _move_once(page, _legal_move(board))
    page.unroute("**/api/v1/rounds/*/actions")
    assert len(calls) >= 2 and calls[0] == calls[1]  # retried with the same sequence number
    rows = [r for r in _steps(live_server) if r[0] == board["round_id"]]
    assert [seq for _, seq, _ in rows] == [1]
    after = board_of(page)
    assert after["next_seq"] == 2 and after["steps_used"] == rows[0][2]
    expect(page.locator("#notice")).to_be_hidden()


def test_a_locked_database_shows_a_retry_notice_then_the_move_lands_once(
        page: Page, live_server: LiveServer) -> None:
    """The server's real answer to a write lock held past its busy timeout is a 503; the page
    says it is reconnecting (no error page), retries the same move and clears the notice."""
    _into_first_round(page, live_server, "locked-1")
    board = board_of(page)
    answers: list[int] = []
    page.on("response", lambda r: answers.append(r.status) if "/actions" in r.url else None)
    locker = sqlite3.connect(live_server.database, isolation_level=None)
    locker.execute("BEGIN IMMEDIATE")  # another writer holds SQLite's write lock
    try:
        page.keyboard.press(ARROWS[_legal_move(board)])
        expect(page.locator("#notice")).to_be_visible(timeout=30_000)
        expect(page.locator("#notice")).to_contain_text("Reconnecting")
        deadline_ms = 30_000
        while 503 not in answers and deadline_ms > 0:
            page.wait_for_timeout(250)
            deadline_ms -= 250
        assert 503 in answers
        assert board_of(page)["next_seq"] == board["next_seq"]  # nothing applied meanwhile
    finally:
        locker.execute("ROLLBACK")
        locker.close()
    wait_for_turn(page, board["next_seq"])
    expect(page.locator("#notice")).to_be_hidden()
    assert answers[-1] == 200
    rows = [r for r in _steps(live_server) if r[0] == board["round_id"]]
    assert [seq for _, seq, _ in rows] == [board["next_seq"]]
    assert page.locator("text=Internal Server Error").count() == 0


def _away_move(board: dict[str, Any]) -> str | None:
    """A legal move that makes the way to the goal longer: the heuristic robot objects."""
    cols, pos = board["cols"], board["position"]
    dist = distances_to_goal(board, set(board["holes"]) | set(board["believed_slippery"]))
    steps = {"up": -cols, "down": cols, "left": -1, "right": 1}
    for name in board["legal_actions"]:
        if not name.startswith("move_"):
            continue
        direction = name.removeprefix("move_")
        target = pos + steps[direction]
        if target in dist and dist[target] > dist.get(pos, 99):  # not into a hole
            return direction
    return None


@pytest.mark.parametrize("expected", ["interrupt_explain", "take_control_explain"])
def test_interventions_are_shown_with_their_explanations(
        page: Page, live_server: LiveServer, shots: Path, expected: str) -> None:
    page.goto(f"{live_server.url}/study/browser_check")
    with next_page(page):
        page.click("#start")
    with next_page(page):
        page.click("#agree")
    with next_page(page):
        page.click("#continue")  # instructions
    for round_number in range(2):
        page.wait_for_selector("body[data-ready='1']")
        for _ in range(6):  # walk on until a move away from the goal is possible
            away = _away_move(board_of(page))
            if away is not None:
                break
            _move_once(page, _legal_move(board_of(page)))
        assert away is not None, "no move away from the goal on this map"
        _move_once(page, away)
        message = page.locator("#robot-message")
        action = message.get_attribute("data-robot-action")
        if action == expected:
            expect(message).to_be_visible()
            explanation = page.locator("#robot-explanation")
            expect(explanation).to_be_visible()
            assert "shorter way" in explanation.inner_text()
            text = message.inner_text()
            assert ("stopped" in text) if expected.startswith("interrupt") else (
                "took control" in text)
            page.screenshot(path=str(shots / f"robot-{expected}.png"))
            return
        play_round(page, "keyboard")
        with next_page(page):
            page.click("#continue")
        if page_kind(page) == "questionnaire":
            with next_page(page):
                _fill_questionnaire(page, "mouse")
        assert round_number == 0
    raise AssertionError(f"never saw {expected}")


def test_invalid_answers_show_per_item_errors_and_change_nothing(
        page: Page, live_server: LiveServer, shots: Path) -> None:
    page.goto(f"{live_server.url}/study/demo?PROLIFIC_PID=errors-1")
    with next_page(page):
        page.click("#start")
    with next_page(page):
        page.click("#agree")
    assert page_kind(page) == "questionnaire"
    page.click("#submit")
    expect(page.locator("#error-summary")).to_be_visible()
    for item in ("age", "gender", "education", "robot_experience"):
        expect(page.locator(f"#error-{item}")).to_be_visible()
    expect(page.locator("#error-gender_self_description")).to_be_hidden()
    page.screenshot(path=str(shots / "questionnaire-errors.png"), full_page=True)
    page.fill("input[name='age']", "7")  # below the allowed range
    page.click("#submit")
    expect(page.locator("#error-age")).to_contain_text("18")
    assert page_kind(page) == "questionnaire"
    with sqlite3.connect(live_server.database) as db:
        stored = db.execute("SELECT COUNT(*) FROM questionnaire_responses q JOIN participants p"
                            " ON p.id = q.participant_id WHERE p.external_id = 'errors-1'")
        assert stored.fetchone() == (0,)


def test_the_completion_page_shows_the_code_and_redirects(
        page: Page, live_server: LiveServer, shots: Path) -> None:
    complete_study(page, live_server, "mouse", None, slug="browser_check", pid="redirect-1")
    expect(page.locator("#completion-code")).to_have_text("BROWSER1")
    page.screenshot(path=str(shots / "complete-redirect.png"))
    page.wait_for_url(lambda url: url.endswith("/health?cc=BROWSER1"), timeout=30_000)
