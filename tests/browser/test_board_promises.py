"""The round page keeps the board's promises (issue 17), in a real browser (Chromium).

The map is SMALL3 (4x4, start bottom left, goal top right):

     0  1f  2H  3G       f: fog      H: hole
     4  5fS 6f  7        S: slippery (cell 5 the participant sees as slippery;
     8  9f 10  11S          cell 11 they do not)
    12B 13H 14  15

From the start (12) the only useful sensor check is up (8): on the right is a hole.
"""

from __future__ import annotations

import sqlite3
from collections.abc import Iterator
from typing import Any

import pytest
import yaml
from playwright.sync_api import Page, Request, Route, expect

from tests.browser.flow_driver import ARROWS, board_of, next_page, wait_for_turn
from tests.live_server import LiveServer, copy_study_config, serve


def _study(slug: str, condition: dict[str, str]) -> str:
    """A one-round study on SMALL3 with one robot (no questionnaires, no demo or practice)."""
    return yaml.safe_dump({
        "slug": slug, "title": "Board check", "description": "One short round.",
        "estimated_minutes": 5,
        "recruitment": {"params": ["PROLIFIC_PID"], "participant_id_param": None},
        "completion": {"code": "BOARD1", "redirect_url": None},
        "consent": {"text": "A test study."},
        "rules": {"max_steps": 50, "sensor_limit": 3},
        "conditions": [condition], "rounds_per_condition": 1,
        "counterbalance": "latin_square", "maps": {"pool": ["SMALL3"], "assignment": "fixed"},
    })


QUIET = _study("promises", {"id": "quiet", "label": "Robot Q", "policy": "no_assist"})
# a robot that takes control of a move into a hole
TAKEOVER = _study("takeover", {"id": "taking_over", "label": "Robot T", "policy": "heuristic",
                               "style": "take_control_explain"})
ACTIONS = "**/api/v1/rounds/*/actions"


@pytest.fixture(scope="module")
def board_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    folder = tmp_path_factory.mktemp("promises")
    studies = copy_study_config(folder / "studies")
    (studies / "promises.yaml").write_text(QUIET)
    (studies / "takeover.yaml").write_text(TAKEOVER)
    with serve(folder, studies, planner_workers=1) as server:
        yield server


def _into_round(page: Page, server: LiveServer, slug: str, pid: str) -> None:
    page.goto(f"{server.url}/study/{slug}?PROLIFIC_PID={pid}")
    for button in ("#start", "#agree", "#continue"):  # welcome, consent, instructions
        with next_page(page):
            page.click(button)
    page.wait_for_selector("body[data-ready='1']")


def _cell(page: Page, cell: int) -> Any:
    return page.locator(f"#board .cell[data-cell='{cell}']")


def _press(page: Page, key: str) -> None:
    before = board_of(page)["next_seq"]
    page.keyboard.press(key)
    wait_for_turn(page, before)


def _sensor_targets(page: Page) -> set[int]:
    """The cells the sensor offers: switch it on, read its marks, switch it off."""
    page.keyboard.press("e")
    expect(page.locator("#sensor-toggle")).to_have_attribute("aria-pressed", "true")
    cells = {int(str(m.get_attribute("data-cell")))
             for m in page.locator("#board .mark--sensor-target").all()}
    page.keyboard.press("Escape")
    expect(page.locator("#sensor-toggle")).to_have_attribute("aria-pressed", "false")
    return cells


def _detect(page: Page, direction: str) -> None:
    page.keyboard.press("e")
    _press(page, ARROWS[direction])


def _stored(server: LiveServer, round_id: int) -> tuple[int, int, int, int]:
    """(turns, steps used, last sequence number, step rows) of a round, from the database."""
    with sqlite3.connect(server.database) as db:
        turns, steps, seq = db.execute(
            "SELECT turns, steps_used, last_seq FROM rounds WHERE id = ?", (round_id,)).fetchone()
        rows = db.execute("SELECT COUNT(*) FROM steps WHERE round_id = ?", (round_id,)).fetchone()
    return int(turns), int(steps), int(seq), int(rows[0])


def test_visited_and_checked_cells_are_drawn_as_seen_and_keep_their_look(
        page: Page, board_server: LiveServer) -> None:
    _into_round(page, board_server, "promises", "seen-1")
    legend = page.locator("#legend")
    expect(legend.locator("[data-legend='checkedSlippery']")).to_have_text("Checked: slippery")
    expect(legend.locator("[data-legend='checkedSafe']")).to_have_text("Checked: safe")
    expect(legend.locator("[data-legend='checkedSafe'] .piece-checked-safe")).to_have_count(1)
    expect(legend.locator("[data-legend='checkedSlippery'] .piece-checked-slippery")
           ).to_have_count(1)
    assert _sensor_targets(page) == {8}  # never the hole (13) on the right
    _press(page, "ArrowUp")  # 12 -> 8
    assert _sensor_targets(page) == {4, 9}  # never the start (12) below
    _detect(page, "right")  # 9 is safe
    expect(_cell(page, 9)).to_have_attribute("data-checked", "safe")
    _press(page, "ArrowUp")  # 8 -> 4: the check stays drawn after a later move
    expect(_cell(page, 9)).to_have_attribute("data-checked", "safe")
    expect(_cell(page, 9).locator(".piece-checked-safe")).to_have_count(1)
    expect(_cell(page, 9)).not_to_have_attribute("data-fog", "1")
    assert _sensor_targets(page) == {0, 5}  # not 8, where the team has been
    _detect(page, "right")  # 5 is slippery
    for key in ("ArrowDown", "ArrowRight"):  # 4 -> 8 -> 9, a cell in the fog
        _press(page, key)
        expect(_cell(page, 5)).to_have_attribute("data-checked", "slippery")
        expect(_cell(page, 5).locator(".piece-checked-slippery")).to_have_count(1)
        expect(_cell(page, 5).locator(".piece-slippery")).to_have_count(1)
    # the fog cell walked on is drawn as seen; a fog cell never reached keeps its fog
    nine = _cell(page, 9)
    expect(nine).to_have_attribute("data-visited", "1")
    expect(nine).not_to_have_attribute("data-fog", "1")
    expect(nine.locator(".piece-fog-veil, .piece-fog-cloud")).to_have_count(0)
    expect(_cell(page, 6)).to_have_attribute("data-fog", "1")
    expect(_cell(page, 6).locator(".piece-fog-cloud")).to_have_count(1)
    # the robot is drawn above everything
    layers = page.eval_on_selector_all("#board .board-root > g",
                                       "gs => gs.map(g => g.classList[0])")
    assert layers[-1] == "layer-avatar"
    assert _sensor_targets(page) == {10}  # not 5 (checked), 8 (visited) or 13 (hole)
    words = page.inner_text("#board-surroundings")
    assert "up: ice checked slippery" in words and "down: a hole" in words


def test_a_hole_in_fog_is_drawn_like_any_hole(page: Page, board_server: LiveServer) -> None:
    """No map shipped has a hole in fog, so the board's own renderer draws one here."""
    _into_round(page, board_server, "promises", "fog-hole-1")
    pieces = page.evaluate("""async () => {
      const { renderBoard } = await import('/static/js/board.js');
      const svg = document.createElementNS('http://www.w3.org/2000/svg', 'svg');
      document.body.appendChild(svg);
      renderBoard(svg, { rows: 2, cols: 2, start: 0, goal: 3, holes: [1], fog: [1, 2],
        position: 0, believed_slippery: [], visited: [0] });
      const pieces = (cell) => [...svg.querySelector(`.cell[data-cell='${cell}']`).children]
        .map((node) => node.getAttribute('class'));
      return { hole: pieces(1), ice: pieces(2) };
    }""")
    # the fog's veil lies under the hole (which is not greyed) and its cloud on top
    assert pieces["hole"] == ["piece-ice", "piece-fog-veil", "piece-hole", "piece-fog-cloud"]
    assert pieces["ice"] == ["piece-ice", "piece-fog-veil", "piece-fog-cloud"]


def test_the_server_refuses_a_pointless_check_and_stores_nothing(
        page: Page, board_server: LiveServer) -> None:
    _into_round(page, board_server, "promises", "refuse-1")
    board = board_of(page)
    url = f"{board_server.url}/api/v1/rounds/{board['round_id']}/actions"

    def refused(direction: str, reason: str) -> None:
        before = _stored(board_server, board["round_id"])
        shown = board_of(page)
        reply = page.request.post(url, data={"seq": shown["next_seq"], "action": "detect",
                                             "direction": direction})
        assert reply.status == 422, reply.text()
        body = reply.json()
        assert body["error"] == "sensor_target_known" and body["detail"]["reason"] == reason
        assert _stored(board_server, board["round_id"]) == before
        assert board_of(page) == shown

    refused("right", "hole")
    _press(page, "ArrowUp")  # 12 -> 8
    refused("down", "start")
    _detect(page, "right")
    refused("right", "known")
    assert _stored(board_server, board["round_id"])[0] == 2  # the move and the one check


def test_a_key_pressed_while_the_robot_thinks_is_answered_not_dropped(
        page: Page, board_server: LiveServer) -> None:
    _into_round(page, board_server, "promises", "thinking-1")
    held: list[Route] = []
    sent: list[Request] = []
    page.on("request", lambda r: sent.append(r) if r.url.endswith("/actions") else None)
    page.route(ACTIONS, lambda route: held.append(route))  # the robot "thinks" till released
    try:
        page.keyboard.press("ArrowUp")
        thinking = page.locator("#thinking")
        expect(thinking).to_be_visible()
        expect(thinking).to_contain_text("moves paused")
        expect(page.locator("#controls")).to_have_attribute("data-paused", "thinking")
        expect(page.locator("#announce-polite")).to_contain_text("The robot is thinking")
        page.keyboard.press("ArrowRight")  # planned before the answer: not used, and said so
        hint = page.locator("#controls-hint")
        expect(hint).to_contain_text("the robot is still deciding")
        expect(hint).to_contain_text("That press was not used")
        expect(page.locator("#announce-polite")).to_contain_text("not used")
        page.locator("[data-move='left']").click(force=True)  # a click too
        expect(page.locator("#controls")).to_have_class("controls is-busy is-poked")
        assert len(held) == 1 and len(sent) == 1
    finally:
        for route in held:
            route.continue_()
        page.unroute(ACTIONS)
    wait_for_turn(page, 1)
    expect(page.locator("#thinking")).to_be_hidden()
    expect(page.locator("#controls-hint")).to_contain_text("Ready: choose your next move")
    board = board_of(page)
    assert board["position"] == 8 and board["next_seq"] == 2  # only the move up was made
    assert len(sent) == 1


def test_after_a_take_control_the_new_position_is_shown_before_the_next_move(
        page: Page, board_server: LiveServer) -> None:
    _into_round(page, board_server, "takeover", "moved-1")
    sent: list[Request] = []
    page.on("request", lambda r: sent.append(r) if r.url.endswith("/actions") else None)
    page.keyboard.press("ArrowRight")  # into the hole: the robot takes control, moves up
    controls = page.locator("#controls")
    expect(controls).to_have_attribute("data-paused", "moved")
    expect(page.locator("body")).to_have_attribute("data-ready", "0")
    hint = page.locator("#controls-hint")
    expect(hint).to_contain_text("The robot moved you: look before your next move")
    expect(page.locator("#board .mark--moved")).to_have_attribute("data-cell", "8")
    expect(page.locator("#robot-message")).to_have_attribute(
        "data-robot-action", "take_control_explain")
    page.keyboard.press("ArrowRight")  # planned from the old cell: not used, and said so
    expect(hint).to_contain_text("That press was not used")
    page.wait_for_selector("body[data-ready='1']")
    expect(hint).to_contain_text("The robot moved you")
    expect(page.locator("#board .mark--moved")).to_have_attribute("data-cell", "8")
    board = board_of(page)
    assert board["position"] == 8 and board["next_seq"] == 2 and len(sent) == 1
    _press(page, "ArrowRight")  # now a move is accepted again, and the mark goes
    expect(page.locator("#board .mark--moved")).to_have_count(0)


def test_the_score_and_falls_change_with_the_fall_message(
        page: Page, board_server: LiveServer) -> None:
    _into_round(page, board_server, "promises", "fall-1")
    page.evaluate("""() => {
      const title = document.getElementById('robot-message-title');
      new MutationObserver(() => {
        if (window.__hudAtMessage === undefined && title.textContent) {
          window.__hudAtMessage = [document.getElementById('hud-falls').textContent,
            document.getElementById('hud-score').textContent];
        }
      }).observe(title, { childList: true, characterData: true, subtree: true });
    }""")
    _press(page, "ArrowRight")  # into the hole
    expect(page.locator("#robot-message-title")).to_contain_text("fall")
    board = board_of(page)
    assert board["falls"] == 1
    assert page.evaluate("window.__hudAtMessage") == ["1", str(int(board["score"]))]


def test_the_reconnecting_notice_never_covers_the_board(
        page: Page, board_server: LiveServer) -> None:
    _into_round(page, board_server, "promises", "notice-1")
    failures: list[int] = []

    def flaky(route: Route) -> None:
        if len(failures) < 3:
            failures.append(1)
            route.abort("connectionreset")
        else:
            route.continue_()

    page.route(ACTIONS, flaky)
    try:
        page.keyboard.press("ArrowUp")
        notice = page.locator("#notice")
        expect(notice).to_be_visible()
        expect(notice).to_contain_text("Reconnecting")
        shown, drawn = notice.bounding_box(), page.locator("#board").bounding_box()
        assert shown is not None and drawn is not None
        apart = (shown["x"] >= drawn["x"] + drawn["width"] or drawn["x"] >= shown["x"]
                 + shown["width"] or shown["y"] >= drawn["y"] + drawn["height"]
                 or drawn["y"] >= shown["y"] + shown["height"])
        assert apart, (shown, drawn)
    finally:
        wait_for_turn(page, 1)
        page.unroute(ACTIONS)
    expect(page.locator("#notice")).to_be_hidden()
