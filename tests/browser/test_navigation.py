"""Navigation that cannot strand a participant (issue 17): Back always lands on the current
step, a returning participant is resumed (second browser, the saved link, the same
recruitment id), and "Stop and withdraw" ends the study with or without deleting the data."""

from __future__ import annotations

import sqlite3
from collections.abc import Iterator
from pathlib import Path

import pytest
from playwright.sync_api import Browser, Page, expect

from tests.browser.conftest import BROWSER_CHECK, LiveServer
from tests.browser.flow_driver import next_page, page_kind, play_round
from tests.live_server import copy_study_config, free_port, serve

# every end but completion with its own code; the decline sends the participant back
OUTCOMES = """
outcomes:
  declined:
    code: NOCONSENT
    redirect_url: "{base}/health?cc={completion_code}&who={recruitment_id}"
  withdrew: {code: WITHDREW1}
"""


@pytest.fixture(scope="module")
def live_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    """The browser-check study, with PROLIFIC_PID as the recruitment id (so a returning
    participant can be recognised by it)."""
    folder = tmp_path_factory.mktemp("nav-server")
    port = free_port()
    studies = copy_study_config(folder / "studies")
    text = BROWSER_CHECK.replace("{base}", f"http://127.0.0.1:{port}").replace(
        "participant_id_param: null", "participant_id_param: PROLIFIC_PID, platform: prolific")
    text += OUTCOMES.replace("{base}", f"http://127.0.0.1:{port}")
    (studies / "browser_check.yaml").write_text(text)
    with serve(folder, studies, port=port, planner_workers=1) as server:
        yield server


def _start(page: Page, server: LiveServer, pid: str) -> None:
    page.goto(f"{server.url}/study/browser_check?PROLIFIC_PID={pid}")
    with next_page(page):
        page.click("#start")


def _row(server: LiveServer, pid: str) -> tuple[str, int, int, int, str]:
    """(status, rounds, answers, events, recruitment) of one participant."""
    with sqlite3.connect(server.database) as db:
        status, key, recruitment = db.execute(
            "SELECT status, id, recruitment FROM participants WHERE external_id = ?",
            (pid,)).fetchone()
        counts = [db.execute(f"SELECT COUNT(*) FROM {table} WHERE participant_id = ?",
                             (key,)).fetchone()[0]
                  for table in ("rounds", "questionnaire_responses", "events")]
    return str(status), *counts, str(recruitment)


def _participants(server: LiveServer, pid: str) -> int:
    with sqlite3.connect(server.database) as db:
        return int(db.execute("SELECT COUNT(*) FROM participants WHERE external_id = ?",
                              (pid,)).fetchone()[0])


def test_back_on_every_kind_of_page_returns_to_the_current_step(
        page: Page, live_server: LiveServer) -> None:
    _start(page, live_server, "nav-back")
    assert page_kind(page) == "consent"
    seen = []
    while True:  # consent, instructions, a round, then the round's questionnaire
        kind = page_kind(page)
        seen.append(kind)
        if kind == "round":
            play_round(page, "keyboard")
        # Back shows this step again: from the first step the entry before is the welcome
        # page (which now sends on to the step), later it is the previous step's /play
        page.go_back()
        page.wait_for_selector("body[data-page]")
        assert page_kind(page) == kind, seen
        if kind == "round":  # the same board, finished, with its summary
            assert page.locator("#board").count() == 1
        page.go_forward()
        page.wait_for_selector("body[data-page]")
        assert page_kind(page) == kind
        if kind == "questionnaire":
            break
        with next_page(page):
            page.click({"consent": "#agree", "instructions": "#continue",
                        "round": "#continue"}[kind])
    assert seen == ["consent", "instructions", "round", "questionnaire"]
    # the welcome page's Start (an old tab) goes to the current step too, never a refusal
    page.goto(f"{live_server.url}/study/browser_check?PROLIFIC_PID=nav-back")
    page.wait_for_selector("body[data-page]")
    assert page_kind(page) != "welcome" and "cannot start" not in page.content()
    assert _participants(live_server, "nav-back") == 1


def test_a_second_browser_resumes_by_the_saved_link_and_by_the_recruitment_id(
        page: Page, browser: Browser, live_server: LiveServer) -> None:
    _start(page, live_server, "nav-resume")
    with next_page(page):
        page.click("#agree")
    assert page_kind(page) == "instructions"
    page.locator("#resume summary").click()
    link = page.locator("#resume-link").get_attribute("href")
    assert link and "/resume/" in link
    other = browser.new_context()
    try:
        second = other.new_page()
        second.goto(link)
        second.wait_for_selector("body[data-page]")
        assert page_kind(second) == "instructions"  # the same step, not a new start
    finally:
        other.close()
    # lost cookies: the study link again with the same recruitment id
    third_context = browser.new_context()
    try:
        third = third_context.new_page()
        third.goto(f"{live_server.url}/study/browser_check?PROLIFIC_PID=nav-resume")
        with next_page(third):
            third.click("#start")
        assert page_kind(third) == "instructions"
        assert "already taken part" not in third.content()
    finally:
        third_context.close()
    assert _participants(live_server, "nav-resume") == 1


def test_withdrawing_keeps_or_deletes_the_data_as_chosen(
        page: Page, browser: Browser, live_server: LiveServer, shots: Path) -> None:
    for pid, choice in (("nav-keep", "keep"), ("nav-delete", "delete")):
        context = browser.new_context()
        try:
            tab = context.new_page()
            _start(tab, live_server, pid)
            with next_page(tab):
                tab.click("#agree")
            with next_page(tab):
                tab.click("#continue")
            play_round(tab, "keyboard")  # something to keep or delete
            before = _row(live_server, pid)
            assert before[1] >= 1 and before[3] >= 1
            with next_page(tab):
                tab.click("#withdraw-link")
            assert page_kind(tab) == "withdraw"
            tab.screenshot(path=str(shots / "withdraw.png"))
            with next_page(tab):
                tab.click("#withdraw-cancel")  # changing one's mind costs nothing
            assert page_kind(tab) == "round" and _row(live_server, pid)[0] == "playing"
            with next_page(tab):
                tab.click("#withdraw-link")
            tab.check(f"input[name='choice'][value='{choice}']")
            with next_page(tab):
                tab.click("#withdraw-confirm")
            expect(tab.locator("#end-title")).to_be_visible()
            assert "withdrawn" in tab.content()
            assert tab.locator("#completion-code").inner_text() == "WITHDREW1"
            assert "paste the code below on Prolific" in tab.locator("#end-message").inner_text()
            status, rounds, answers, events, recruitment = _row(live_server, pid)
            assert status == "withdrawn"
            if choice == "keep":
                assert rounds == before[1] and events >= before[3] and recruitment != "{}"
            else:
                assert (rounds, answers, events, recruitment) == (0, 0, 0, "{}")
            # Back after withdrawing shows the end, never the round
            tab.go_back()
            tab.wait_for_selector("body[data-page]")
            assert page_kind(tab) == "end" and "withdrawn" in tab.content()
            assert _row(live_server, pid)[0] == "withdrawn"
        finally:
            context.close()


def test_declining_consent_shows_its_own_end_page_code_and_way_back(
        page: Page, live_server: LiveServer, shots: Path) -> None:
    _start(page, live_server, "nav-decline")
    page.click("#decline")
    with next_page(page):
        page.click("#decline-confirm")
    assert page_kind(page) == "end"
    assert page.locator("[data-outcome]").get_attribute("data-outcome") == "declined"
    assert page.locator("#completion-code").inner_text() == "NOCONSENT"
    back = page.locator("#end-continue").get_attribute("href")
    assert back == f"{live_server.url}/health?cc=NOCONSENT&who=nav-decline"
    assert page.locator("#withdraw-link").count() == 0  # nothing left to withdraw from
    page.screenshot(path=str(shots / "end-declined.png"))
    page.click("#copy-code")
    expect(page.locator("#copy-status")).not_to_be_empty()
    assert _row(live_server, "nav-decline")[0] == "declined"
