"""The comprehension check in a real browser (a wrong try shows which question was wrong and
the instructions it is about again; a right one moves on; using up the tries ends the study
with its own code), Back on the check and the transition pages, and the time the browser
reports for every page (``page_visits``)."""

from __future__ import annotations

import json
import re
from collections.abc import Iterator
from datetime import datetime
from pathlib import Path

import pytest
from playwright.sync_api import Page, expect

from backend.api.pages import templates
from backend.study.definitions.instruments import INSTRUCTION_SECTIONS
from backend.study.definitions.loading import load_study
from tests.browser.checks_study import (
    RIGHT,
    WRONG,
    checks_server,
    rows,
    study_folder,
    wait_for,
)
from tests.browser.flow_driver import next_page, page_kind
from tests.live_server import LiveServer


@pytest.fixture(scope="module")
def live_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    with checks_server(tmp_path_factory.mktemp("checks-server")) as server:
        yield server


def _to_the_check(page: Page, server: LiveServer, pid: str) -> None:
    page.goto(f"{server.url}/study/checks?PROLIFIC_PID={pid}")
    with next_page(page):
        page.click("#start")
    for button in ("#agree", "#continue"):  # consent, instructions
        page.wait_for_timeout(150)  # a little time on each page, for the time reports
        with next_page(page):
            page.click(button)
    assert page_kind(page) == "comprehension"


def _answer(page: Page, answers: dict[str, str]) -> None:
    for item, value in answers.items():
        page.check(f"input[name='{item}'][value='{value}']")


def _back_and_forward(page: Page, kind: str) -> None:
    """Back lands on the current step (the server's /play), and so does Forward."""
    page.go_back()
    page.wait_for_selector("body[data-page]")
    assert page_kind(page) == kind
    page.go_forward()
    page.wait_for_selector("body[data-page]")
    assert page_kind(page) == kind


def _tries(server: LiveServer, pid: str) -> dict[str, list[tuple[str, str, float]]]:
    (person,) = rows(server, "SELECT id FROM participants WHERE external_id = ?", pid)
    found: dict[str, list[tuple[str, str, float]]] = {}
    for row in rows(server, "SELECT context, item_id, value, scored FROM questionnaire_responses"
                    " WHERE participant_id = ? AND instrument = 'my_check' ORDER BY context, "
                    "item_id", person["id"]):
        found.setdefault(row["context"], []).append((row["item_id"], row["value"], row["scored"]))
    return found


def test_a_wrong_try_shows_its_question_and_instructions_and_a_right_one_moves_on(
        page: Page, live_server: LiveServer, shots: Path) -> None:
    _to_the_check(page, live_server, "cc-retry")
    expect(page.locator("#attempt-info")).to_have_text("Try 1 of 2.")
    assert page.locator("#review").count() == 0
    assert page.locator("section[aria-labelledby^='how-']").count() == 0
    # nothing chosen: the page says so (an alert), and no try is used up
    page.click("#submit")
    expect(page.locator("#error-summary")).to_be_visible()
    expect(page.locator("#error-summary-title")).to_have_text("Please answer 2 more questions")
    expect(page.locator("#error-fall")).to_have_text("Please choose an answer.")
    expect(page.locator("input[name='fall']").first).to_be_focused()
    assert _tries(live_server, "cc-retry") == {}
    _answer(page, {"fall": WRONG["fall"], "sensor": RIGHT["sensor"]})
    expect(page.locator("#error-fall")).to_be_hidden()  # answered: settled
    page.screenshot(path=str(shots / "comprehension-1.png"), full_page=True)
    with next_page(page):
        page.click("#submit")

    assert page_kind(page) == "comprehension"
    review = page.locator("#review")
    expect(review).to_be_visible()
    expect(review).to_be_focused()  # a screen reader starts at what went wrong
    expect(page.locator("#review-title")).to_have_text("Not quite: 1 of your answers was not right")
    expect(page.locator("#review-wrong li")).to_have_text(
        ["Question 1: What happens when the robot steps onto slippery ice?"])
    # the instructions' own section about ice, and no other
    ice = page.locator("#review-sections section[aria-labelledby='how-ice']")
    expect(ice).to_be_visible()
    expect(ice.locator("h2#how-ice")).to_have_text("Holes and slippery ice")
    expect(ice).to_contain_text("After a fall the robot goes back to the start")
    assert page.locator("section[aria-labelledby^='how-']").count() == 1
    expect(page.locator("#q-fall")).to_have_class(re.compile(r"\bwas-wrong\b"))
    expect(page.locator("#q-sensor")).not_to_have_class(re.compile(r"\bwas-wrong\b"))
    expect(page.locator("#wrong-fall")).to_contain_text("Holes and slippery ice")
    expect(page.locator("#attempt-info")).to_have_text("Try 2 of 2. This is your last try.")
    # the right answer is kept for the next try, the wrong one is not
    assert page.is_checked(f"input[name='sensor'][value='{RIGHT['sensor']}']")
    assert page.locator("input[name='fall']:checked").count() == 0
    page.screenshot(path=str(shots / "comprehension-2.png"), full_page=True)
    _back_and_forward(page, "comprehension")
    expect(page.locator("#review")).to_be_visible()

    _answer(page, {"fall": RIGHT["fall"]})
    with next_page(page):
        page.click("#submit")
    assert page_kind(page) == "transition"
    expect(page.locator("#transition-title")).to_have_text("First, a practice round")
    expect(page.locator("#transition-text p")).to_have_text(["This round does not count."])
    assert page.locator("#transition-robot").count() == 0  # no robot is introduced here
    _back_and_forward(page, "transition")
    with next_page(page):
        page.click("#continue")
    assert page_kind(page) == "round"
    assert page.locator("#hud-robot-label").inner_text() == "Practice robot"
    tries = _tries(live_server, "cc-retry")
    assert tries == {"attempt_1": [("fall", "nothing", 0.0), ("sensor", "certain", 1.0)],
                     "attempt_2": [("fall", "fall", 1.0), ("sensor", "certain", 1.0)]}


def test_using_up_the_tries_ends_the_study_with_the_failed_checks_code(
        page: Page, live_server: LiveServer, shots: Path) -> None:
    _to_the_check(page, live_server, "cc-fail")
    for _ in range(2):
        _answer(page, WRONG)
        with next_page(page):
            page.click("#submit")
    assert page_kind(page) == "end"
    assert page.locator("[data-outcome]").get_attribute("data-outcome") == "failed_checks"
    expect(page.locator("#end-title")).to_have_text("The study ends here")
    expect(page.locator("#completion-code")).to_have_text("FAILCODE")
    expect(page.locator("#end-message")).to_contain_text("paste the code below on Prolific")
    assert page.locator("#withdraw-link").count() == 0
    page.screenshot(path=str(shots / "end-failed-checks.png"))
    page.go_back()  # the end stays the end
    page.wait_for_selector("body[data-page]")
    assert page_kind(page) == "end"
    (person,) = rows(live_server, "SELECT status, checks FROM participants "
                     "WHERE external_id = 'cc-fail'")
    assert person["status"] == "failed_checks"
    assert json.loads(person["checks"])["comprehension"] == {
        "attempts": 2, "wrong": ["fall", "sensor"], "passed": False}


def test_every_page_passed_has_its_time_recorded(page: Page, live_server: LiveServer) -> None:
    """The server notes when each page was entered and left; the browser reports its active
    time there (each report the time since the last, summed by the server; one report per
    page load is marked `shown`)."""
    _to_the_check(page, live_server, "cc-time")
    page.wait_for_timeout(400)
    _answer(page, {"fall": WRONG["fall"], "sensor": RIGHT["sensor"]})
    with next_page(page):
        page.click("#submit")
    page.wait_for_timeout(400)
    _answer(page, {"fall": RIGHT["fall"]})
    with next_page(page):
        page.click("#submit")
    page.wait_for_timeout(200)
    with next_page(page):
        page.click("#continue")  # the transition
    assert page_kind(page) == "round"
    (person,) = rows(live_server, "SELECT id FROM participants WHERE external_id = 'cc-time'")

    def visits() -> list[dict[str, object]] | None:
        found = [dict(r) for r in rows(live_server, "SELECT * FROM page_visits WHERE "
                                       "participant_id = ? ORDER BY page_index", person["id"])]
        passed = found[:4]
        done = len(passed) == 4 and all(v["active_ms"] and v["shown_count"] for v in passed)
        return found if done else None

    found = wait_for(visits)
    assert found, rows(live_server, "SELECT * FROM page_visits")
    assert [(v["page_index"], v["kind"]) for v in found[:5]] == [
        (0, "consent"), (1, "instructions"), (2, "comprehension"), (3, "transition"),
        (4, "round")]
    for visit in found[:4]:  # the pages passed: entered, left, and time spent on them
        entered = datetime.fromisoformat(str(visit["entered_at"]))
        left = datetime.fromisoformat(str(visit["left_at"]))
        assert left >= entered
        assert 0 < float(visit["active_ms"]) <= (left - entered).total_seconds() * 1000 + 1500
        assert visit["hidden_ms"] is not None
    check = found[2]
    assert check["name"] == "my_check"
    assert check["shown_count"] == 2  # two loads of the check: two reports marked shown
    assert float(check["active_ms"]) >= 700  # both loads' time, summed
    assert found[3]["name"] == "before_practice"
    assert found[4]["left_at"] is None  # the round is where the participant is


def test_every_instructions_section_a_check_can_name_exists(tmp_path: Path) -> None:
    """A comprehension item names an instructions section (the config's `instructions:`);
    each one must be a section of the instructions page, in the page's order."""
    config = load_study(study_folder(tmp_path) / "checks.yaml")
    shown = templates.env.from_string(
        '{% from "partials/how.html" import how_section with context %}'
        "{% for name in names %}{{ how_section(name) }}{% endfor %}").render(
        study=config, names=INSTRUCTION_SECTIONS)
    page = templates.env.get_template("instructions.html").render(
        study=config, page={"kind": "instructions", "progress": None})
    found = re.findall(r'<section aria-labelledby="how-(\w+)">', page)
    assert found == list(INSTRUCTION_SECTIONS)
    assert re.findall(r'<section aria-labelledby="how-(\w+)">', shown) == found
