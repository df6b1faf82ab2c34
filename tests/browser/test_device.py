"""The device check and the phone layout (issue 17) in Chromium against the real server.

Two test-only studies: ``laptop_only`` (the shipped lab studies' policy: a window of at least
1000 x 600 and a fine pointer, a screened_out code and redirect on Prolific) and
``phone_ok`` (the default policy: phones get the phone layout; heuristic robots that
interrupt with an explanation, and hold each answer a moment so "thinking" shows). Phones are
Playwright's emulation: 390 x 844, ``is_mobile`` and ``has_touch`` (a coarse pointer only)."""

from __future__ import annotations

import json
import sqlite3
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from playwright.sync_api import Browser, BrowserContext, Page, expect

from tests.api.walker import distances_to_goal, greedy_move
from tests.browser.flow_driver import board_of, next_page, page_kind, play_round, wait_for_turn
from tests.browser.test_participant import _fill_questionnaire
from tests.live_server import LiveServer, copy_study_config, free_port, serve

PHONE: dict[str, Any] = {"viewport": {"width": 390, "height": 844}, "is_mobile": True,
                         "has_touch": True, "device_scale_factor": 2}
LAPTOP: dict[str, Any] = {"viewport": {"width": 1366, "height": 768}}
REASON = ("This study needs a window at least 1000 x 600 pixels; yours is 390 x 844. This "
          "study needs a mouse or a trackpad; this device has only a touch screen.")

LAPTOP_ONLY = """
slug: laptop_only
title: "Laptop only"
description: "A study for computers."
estimated_minutes: 5
recruitment: {params: [PROLIFIC_PID], participant_id_param: PROLIFIC_PID, platform: prolific}
completion: {code: "LAPTOP1"}
outcomes:
  screened_out:
    code: "NODEVICE1"
    redirect_url: "{base}/health?cc={completion_code}&who={recruitment_id}"
consent: {text: "A test study."}
device: {min_width: 1000, min_height: 600, small_screen: refuse, pointer: fine}
conditions:
  - {id: interrupting, label: "Robot A", policy: heuristic, style: interrupt_explain}
rounds_per_condition: 1
counterbalance: latin_square
maps: {pool: [SMALL3]}
"""
PHONE_OK = """
slug: phone_ok
title: "Phones welcome"
description: "Two short rounds, on any device."
estimated_minutes: 5
recruitment: {params: [PROLIFIC_PID], participant_id_param: PROLIFIC_PID}
completion: {code: "PHONE1"}
consent: {text: "A test study."}
conditions:
  - {id: stopping, label: "Robot A", policy: heuristic, style: interrupt_explain,
     min_decision_time_s: 0.8}
  - {id: stopping_too, label: "Robot B", policy: heuristic, style: interrupt_explain,
     min_decision_time_s: 0.8}
rounds_per_condition: 1
counterbalance: latin_square
maps: {pool: [SMALL3, SMALL4]}
questionnaires: {post_round: [trust], post_study_ranking: true}
"""


@pytest.fixture(scope="module")
def live_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    folder = tmp_path_factory.mktemp("device-server")
    port = free_port()
    studies = copy_study_config(folder / "studies")
    for shipped in studies.glob("*.yaml"):  # only this module's studies (and the instruments)
        shipped.unlink()
    (studies / "laptop_only.yaml").write_text(
        LAPTOP_ONLY.replace("{base}", f"http://127.0.0.1:{port}"))
    (studies / "phone_ok.yaml").write_text(PHONE_OK)
    with serve(folder, studies, port=port, planner_workers=1) as server:
        yield server


@pytest.fixture
def phone(browser: Browser) -> Iterator[BrowserContext]:
    context = browser.new_context(**PHONE)
    yield context
    context.close()


@pytest.fixture
def laptop(browser: Browser) -> Iterator[BrowserContext]:
    context = browser.new_context(**LAPTOP)
    yield context
    context.close()


def _participants(server: LiveServer, study: str) -> list[tuple[str | None, str | None]]:
    """(external id, stored device) of every participant of ``study``."""
    with sqlite3.connect(server.database) as db:
        return list(db.execute("SELECT external_id, device FROM participants "
                               "WHERE study_slug = ?", (study,)))


def _in_viewport(page: Page, selector: str) -> dict[str, float]:
    box = page.locator(selector).bounding_box()
    size = page.viewport_size
    assert box is not None and size is not None, selector
    assert box["x"] >= 0 and box["y"] >= 0, (selector, box)
    assert box["x"] + box["width"] <= size["width"] + 0.5, (selector, box, size)
    assert box["y"] + box["height"] <= size["height"] + 0.5, (selector, box, size)
    return box


def _no_sideways_scrolling(page: Page) -> None:
    overflow = page.evaluate("() => document.documentElement.scrollWidth - window.innerWidth")
    assert overflow <= 0, f"{page_kind(page)} scrolls sideways by {overflow}px"


# --- the laptop-only study --------------------------------------------------------------------
def test_a_phone_gets_the_please_use_a_computer_page_and_nothing_is_stored(
        phone: BrowserContext, live_server: LiveServer, shots: Path) -> None:
    page = phone.new_page()
    page.goto(f"{live_server.url}/study/laptop_only?PROLIFIC_PID=phone-1")
    # the welcome page warns at once, with the very sentence the server will give
    expect(page.locator("#device-warning")).to_be_visible()
    expect(page.locator("#device-warning-reason")).to_have_text(REASON)
    expect(page.locator(".facts")).to_contain_text("Use a laptop or desktop computer")
    _no_sideways_scrolling(page)
    page.screenshot(path=str(shots / "device-welcome-warning-390x844.png"))
    with page.expect_response(f"{live_server.url}/study/laptop_only/start") as answer, \
            next_page(page):
        page.tap("#start")
    assert answer.value.status == 403
    assert page_kind(page) == "device"
    expect(page.locator("h1")).to_have_text("Please use a laptop or desktop computer")
    expect(page.locator("#device-reason")).to_have_text(REASON)
    # what to do on Prolific, the screened_out code and the way back to Prolific
    expect(page.locator("#end-message")).to_contain_text("Prolific")
    expect(page.locator("#completion-code")).to_have_text("NODEVICE1")
    expect(page.locator("#end-continue")).to_have_attribute(
        "href", f"{live_server.url}/health?cc=NODEVICE1&who=phone-1")
    expect(page.locator("#device-back")).to_have_attribute(
        "href", "/study/laptop_only?PROLIFIC_PID=phone-1")
    _no_sideways_scrolling(page)
    page.screenshot(path=str(shots / "device-refused-390x844.png"), full_page=True)
    assert _participants(live_server, "laptop_only") == []  # no participant, no device row
    assert page.context.cookies() == []  # and no session


def test_the_same_study_starts_on_a_laptop_and_stores_what_was_measured(
        laptop: BrowserContext, live_server: LiveServer) -> None:
    page = laptop.new_page()
    page.goto(f"{live_server.url}/study/laptop_only?PROLIFIC_PID=laptop-1")
    expect(page.locator("#device-warning")).to_be_hidden()
    with next_page(page):
        page.click("#start")
    assert page_kind(page) == "consent"
    [(external, stored)] = _participants(live_server, "laptop_only")
    assert external == "laptop-1" and stored is not None
    assert json.loads(stored) == {"width": 1366, "height": 768, "pointer": "fine",
                                  "any_fine_pointer": True, "touch": False, "hover": True}


def test_a_laptop_window_made_too_small_is_warned_and_refused(
        laptop: BrowserContext, live_server: LiveServer) -> None:
    page = laptop.new_page()
    page.goto(f"{live_server.url}/study/laptop_only?PROLIFIC_PID=small-window")
    expect(page.locator("#device-warning")).to_be_hidden()
    page.set_viewport_size({"width": 900, "height": 700})  # the warning follows the window
    reason = "This study needs a window at least 1000 x 600 pixels; yours is 900 x 700."
    expect(page.locator("#device-warning-reason")).to_have_text(reason)
    with next_page(page):
        page.click("#start")
    expect(page.locator("#device-reason")).to_have_text(reason)
    assert all(external != "small-window" for external, _ in
               _participants(live_server, "laptop_only"))


# --- the phone layout --------------------------------------------------------------------------
def _away_move(board: dict[str, Any]) -> str | None:
    """A legal move that lengthens the way to the goal (the heuristic robot stops it)."""
    cols, here = board["cols"], board["position"]
    distance = distances_to_goal(board, set(board["holes"]) | set(board["believed_slippery"]))
    steps = {"up": -cols, "down": cols, "left": -1, "right": 1}
    for action in board["legal_actions"]:
        direction = action.removeprefix("move_")
        if action.startswith("move_") and distance.get(here + steps[direction], -1) > \
                distance.get(here, 99):
            return direction
    return None


def _into_round(page: Page, server: LiveServer, pid: str) -> None:
    page.goto(f"{server.url}/study/phone_ok?PROLIFIC_PID={pid}")
    expect(page.locator("#device-warning")).to_be_hidden()
    _no_sideways_scrolling(page)
    with next_page(page):
        page.locator("#start").click()
    for _ in range(5):
        _no_sideways_scrolling(page)
        if page_kind(page) == "round":
            page.wait_for_selector("body[data-ready='1']")
            return
        with next_page(page):
            page.locator("#agree" if page_kind(page) == "consent" else "#continue").click()
    raise AssertionError("no round reached")


def _move(page: Page, direction: str, *, touch: bool) -> None:
    before = board_of(page)["next_seq"]
    button = page.locator(f"[data-move='{direction}']")
    button.tap() if touch else button.click()
    wait_for_turn(page, before)


@pytest.mark.parametrize("device", ["phone", "laptop"])
def test_the_board_and_the_robots_stop_are_in_view_together(
        device: str, request: pytest.FixtureRequest, live_server: LiveServer,
        shots: Path) -> None:
    context: BrowserContext = request.getfixturevalue(device)
    touch = device == "phone"
    page = context.new_page()
    _into_round(page, live_server, f"layout-{device}")
    hint = page.locator("#controls-hint")
    if touch:
        expect(hint).to_have_text("Move: tap an arrow. Sensor: tap Sensor, then an arrow (tap "
                                  "Sensor again to cancel).")
        expect(page.locator("#robot-message-text")).to_have_text(
            "Choose a move to start: tap an arrow below.")
    else:
        expect(hint).to_contain_text("arrow keys")
    for _ in range(6):  # walk on until a move away from the goal is possible
        away = _away_move(board_of(page))
        if away is not None:
            break
        _move(page, greedy_move(board_of(page))[1], touch=touch)
    assert away is not None, "no move away from the goal on this map"
    # the robot thinks (its answer is held 0.8 s): the pill is in view, not on the top row
    before = board_of(page)["next_seq"]
    button = page.locator(f"[data-move='{away}']")
    button.tap() if touch else button.click()
    expect(page.locator("#thinking")).to_be_visible()
    pill = _in_viewport(page, "#thinking")
    board = _in_viewport(page, "#board")
    if touch:  # on a phone it has a line of its own above the board (on a laptop it lies
        # over the board's top edge, as it always did)
        top_row_bottom = board["y"] + board["height"] / board_of(page)["rows"]
        assert not (pill["y"] < top_row_bottom and pill["y"] + pill["height"] > board["y"]), (
            "the thinking pill covers the board's top row", pill, board)
        page.screenshot(path=str(shots / "device-thinking-390x844.png"))
    wait_for_turn(page, before)
    message = page.locator("#robot-message")
    expect(message).to_have_attribute("data-robot-action", "interrupt_explain")
    expect(message).to_contain_text("The robot stopped your move")
    expect(page.locator("#robot-explanation")).to_be_visible()
    # board, message and controls inside the window at once, and nothing had to scroll
    _in_viewport(page, "#board")
    _in_viewport(page, "#robot-message")
    for direction in ("up", "left", "down", "right"):
        _in_viewport(page, f"[data-move='{direction}']")
    _in_viewport(page, "#sensor-toggle")
    assert page.evaluate("() => [window.scrollX, window.scrollY]") == [0, 0]
    _no_sideways_scrolling(page)
    if touch:
        assert "arrow keys" not in hint.inner_text()
        assert "arrow keys" not in page.inner_text("#robot-message")
    size = page.viewport_size
    assert size is not None
    page.screenshot(path=str(shots / f"device-round-{size['width']}x{size['height']}.png"))


def test_every_page_of_a_study_fits_a_phone_without_scrolling_sideways(
        phone: BrowserContext, live_server: LiveServer, shots: Path) -> None:
    page = phone.new_page()
    _into_round(page, live_server, "walk-phone")
    seen = []
    for _ in range(12):
        kind = page_kind(page)
        seen.append(kind)
        _no_sideways_scrolling(page)
        if kind == "complete":
            break
        page.screenshot(path=str(shots / f"device-{kind}-390x844.png"), full_page=True)
        if kind == "round":
            play_round(page, "mouse")
        with next_page(page):
            if kind == "questionnaire":
                _fill_questionnaire(page, "mouse")
            elif kind == "ranking":
                page.locator("#ranking [data-key]").first.locator(
                    "[data-move='down']").click()
                page.click("#submit")
            else:
                page.click("#continue")
    assert {"round", "questionnaire", "ranking", "complete"} <= set(seen), seen
    # and the end page of a participant who declines (another phone: no session yet)
    declined = phone.browser.new_context(**PHONE).new_page()  # type: ignore[union-attr]
    declined.goto(f"{live_server.url}/study/phone_ok?PROLIFIC_PID=decline-phone")
    with next_page(declined):
        declined.click("#start")
    declined.click("#decline")
    with next_page(declined):
        declined.click("#decline-confirm")
    assert page_kind(declined) == "end"
    _no_sideways_scrolling(declined)
    declined.screenshot(path=str(shots / "device-end-390x844.png"), full_page=True)
    declined.context.close()


# --- the JSON API and the start form -----------------------------------------------------------
def _device(**changes: Any) -> dict[str, Any]:
    return {"width": 1366, "height": 768, "pointer": "fine", "any_fine_pointer": True,
            "touch": False, "hover": True, **changes}


def _enter(server: LiveServer, pid: str, **body: Any) -> httpx.Response:
    return httpx.post(f"{server.url}/api/v1/studies/laptop_only/participants",
                      json={"recruitment": {"PROLIFIC_PID": pid}, **body})


def test_the_api_refuses_a_device_the_study_does_not_take_and_creates_nothing(
        live_server: LiveServer) -> None:
    small = _device(width=390, height=844, pointer="coarse", any_fine_pointer=False,
                    touch=True, hover=False)
    answer = _enter(live_server, "api-phone", device=small)
    assert answer.status_code == 403
    body = answer.json()
    assert body["error"] == "device_not_supported"
    assert body["message"] == body["detail"]["reason"] == REASON
    assert "set-cookie" not in answer.headers
    assert all(e != "api-phone" for e, _ in _participants(live_server, "laptop_only"))
    # a fitting device enters and is stored; an API client that measures nothing is not checked
    assert _enter(live_server, "api-laptop", device=_device()).status_code == 201
    key = live_server.entry_key("laptop_only")
    assert _enter(live_server, "api-bot", entry_key=key).status_code == 201
    stored = dict(_participants(live_server, "laptop_only"))
    assert json.loads(stored["api-laptop"] or "null") == _device()
    assert json.loads(stored["api-bot"] or "null") is None


@pytest.mark.parametrize("bad", [
    _device(width="1366"), _device(width=1366.5), _device(width=0), _device(height=10**6),
    _device(pointer="mouse"), _device(touch="no"), _device(hover=1), _device(screen=1),
    {k: v for k, v in _device().items() if k != "pointer"}, "1366x768"])
def test_the_api_refuses_bad_device_values_with_a_422_and_creates_nothing(
        bad: Any, live_server: LiveServer) -> None:
    before = _participants(live_server, "laptop_only")
    answer = _enter(live_server, "api-bad", device=bad)
    assert answer.status_code == 422
    assert answer.json()["error"] == "invalid_request"
    assert any(d["field"].startswith("body.device") for d in answer.json()["detail"])
    assert _participants(live_server, "laptop_only") == before


FORM = {"PROLIFIC_PID": "form-bad", "device_width": "1366", "device_height": "768",
        "device_pointer": "fine", "device_any_fine_pointer": "true", "device_touch": "false",
        "device_hover": "true"}


@pytest.mark.parametrize("form", [
    {**FORM, "device_width": "wide"}, {**FORM, "device_height": "-5"},
    {**FORM, "device_width": "0"}, {**FORM, "device_width": "1366.0"},
    {**FORM, "device_touch": "1"}, {**FORM, "device_hover": ""},
    {**FORM, "device_pointer": "mouse"},
    {k: v for k, v in FORM.items() if k != "device_touch"}])  # one field missing
def test_the_start_form_with_an_unreadable_device_is_a_400_page_and_stores_nothing(
        form: dict[str, str], live_server: LiveServer) -> None:
    answer = httpx.post(f"{live_server.url}/study/laptop_only/start", data=form)
    assert answer.status_code == 400 and "Please start again" in answer.text
    assert "set-cookie" not in answer.headers
    assert all(e != "form-bad" for e, _ in _participants(live_server, "laptop_only"))


def test_the_start_form_without_a_measurement_is_not_checked(live_server: LiveServer) -> None:
    """No JavaScript: nothing measured, nothing refused, nothing stored about the device."""
    answer = httpx.post(f"{live_server.url}/study/laptop_only/start",
                        data={"PROLIFIC_PID": "no-js"})
    assert answer.status_code == 303 and answer.headers["location"] == "/play"
    assert json.loads(dict(_participants(live_server, "laptop_only"))["no-js"] or "null") is None


@pytest.mark.parametrize("device", ["phone", "laptop"])
def test_the_instructions_describe_the_controls_of_the_device_in_hand(
        device: str, request: pytest.FixtureRequest, live_server: LiveServer) -> None:
    page = request.getfixturevalue(device).new_page()
    page.goto(f"{live_server.url}/study/phone_ok?PROLIFIC_PID=controls-{device}")
    with next_page(page):
        page.locator("#start").click()
    with next_page(page):
        page.locator("#agree").click()
    assert page_kind(page) == "instructions"
    keys, taps = page.locator(".for-keys"), page.locator(".for-touch")
    if device == "phone":
        expect(taps).to_be_visible()
        expect(keys).to_be_hidden()
        expect(taps).to_contain_text("Tap the Up / Left / Down / Right arrows")
    else:
        expect(keys).to_be_visible()
        expect(taps).to_be_hidden()
        expect(keys).to_contain_text("Arrow keys")
