"""The pages about the robots in a real browser: the transition that introduces each new robot
and the questionnaire after a round name it with its colour; the ranking starts in each
participant's own random order (kept on reload) and asks before it takes the list untouched;
the debriefing comes before the completion page. The rounds are played over the HTTP API;
the browser takes the participant over with the resume link."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from playwright.sync_api import Browser, Page, expect

from tests.browser.checks_study import (
    NEUTRAL,
    ROBOTS,
    Walker,
    checks_server,
    plan_of,
    rows,
    take_over,
)
from tests.browser.flow_driver import next_page, page_kind, tab_to
from tests.live_server import LiveServer

TRANSITION_PARAGRAPHS = ["From now on every round counts."]


@pytest.fixture(scope="module")
def live_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    with checks_server(tmp_path_factory.mktemp("robots-server")) as server:
        yield server


def _rgb(colour: str | None) -> str:
    if colour is None:
        return NEUTRAL
    r, g, b = (int(colour[i:i + 2], 16) for i in (1, 3, 5))
    return f"rgb({r}, {g}, {b})"


def _background(page: Page, selector: str) -> str:
    return str(page.eval_on_selector(selector, "el => getComputedStyle(el).backgroundColor"))


def _back_and_forward(page: Page, kind: str) -> None:
    for move in (page.go_back, page.go_forward):
        move()
        page.wait_for_selector("body[data-page]")
        assert page_kind(page) == kind


def _main_robots(server: LiveServer, pid: str) -> list[str]:
    return [p["condition"] for p in plan_of(server, pid)
            if p["kind"] == "round" and p["round_kind"] == "main"]


def test_transitions_and_questionnaires_name_the_robot(
        page: Page, live_server: LiveServer, shots: Path) -> None:
    walker = Walker(live_server, "robots-named")
    robots = _main_robots(live_server, "robots-named")
    walker.until(lambda p: p["kind"] == "round" and p["round_kind"] == "practice")
    walker.play()
    take_over(page, live_server, walker)  # the finished practice round, with its summary
    assert page_kind(page) == "round"
    with next_page(page):
        page.click("#continue")
    for number, robot in enumerate(robots):
        label, colour = ROBOTS[robot]
        # the page before the robot's first round introduces it
        assert page_kind(page) == "transition"
        expect(page.locator("#robot-name")).to_have_text(label)
        expect(page.locator("#transition-robot")).to_be_visible()
        stripe = page.eval_on_selector("#transition-robot",
                                       "el => getComputedStyle(el).borderLeftColor")
        assert stripe == _rgb(colour)
        text = page.locator("#transition-text p")
        if number == 0:  # before the main rounds too: both texts, the first page's title
            expect(page.locator("#transition-title")).to_have_text("Now the real rounds")
            expect(text).to_have_text([*TRANSITION_PARAGRAPHS, f"You will now work with {label}."])
            page.screenshot(path=str(shots / "transition-robot.png"), full_page=True)
            _back_and_forward(page, "transition")
        else:
            expect(page.locator("#transition-title")).to_have_text("A new robot")
            expect(text).to_have_text([f"You will now work with {label}."])
        with next_page(page):
            page.click("#continue")
        assert page_kind(page) == "round"
        walker.refresh()
        walker.step()  # the round, played over the API
        page.reload()
        # the questionnaire after the round asks about this robot
        assert page_kind(page) == "questionnaire"
        expect(page.locator("#about-robot")).to_have_text(
            f"About {label}, the robot you just played with")
        assert _background(page, "#about-robot .robot-swatch") == _rgb(colour)
        labelled_by = page.get_attribute("#questionnaire", "aria-labelledby")
        assert labelled_by == "instrument-title about-robot"
        # round 1's questionnaire carries the attention check as an ordinary item
        assert page.locator("#q-attn_1").count() == (1 if number == 0 else 0)
        if number == 0:
            page.screenshot(path=str(shots / "questionnaire-robot.png"), full_page=True)
        walker.step()
        page.reload()
    assert page_kind(page) == "ranking"


def _shown(tab: Page) -> list[tuple[str, str]]:
    """(key, label) of each ranking row, top first: the page's opaque keys, never ids."""
    shown = tab.eval_on_selector_all(
        "#ranking [data-key]",
        "rows => rows.map(r => [r.dataset.key, r.querySelector('.rank-name').textContent])")
    return [(str(key), str(label).strip()) for key, label in shown]


def _at_ranking(browser: Browser, server: LiveServer,
                pid: str) -> tuple[Page, list[tuple[str, str]]]:
    walker = Walker(server, pid)
    walker.until(lambda p: p["kind"] == "ranking")
    walker.close()
    tab = browser.new_context(viewport={"width": 1280, "height": 800}).new_page()
    take_over(tab, server, walker)
    assert page_kind(tab) == "ranking"
    return tab, _shown(tab)


def _start_order(server: LiveServer, pid: str) -> list[str]:
    (ranking,) = [p for p in plan_of(server, pid) if p["kind"] == "ranking"]
    return [str(c) for c in ranking["conditions"]]


def _ranks(server: LiveServer, pid: str) -> list[str]:
    (person,) = rows(server, "SELECT id FROM participants WHERE external_id = ?", pid)
    return [r["item_id"] for r in rows(
        server, "SELECT item_id FROM questionnaire_responses WHERE participant_id = ? AND "
        "instrument = 'ranking' ORDER BY numeric", person["id"])]


def test_each_participant_ranks_from_their_own_start_order_and_confirms_it_untouched(
        browser: Browser, live_server: LiveServer, shots: Path) -> None:
    # the order is drawn when a participant's place is settled (at consent) and stored:
    # take part until two differ
    orders: dict[str, list[str]] = {}
    for i in range(20):
        pid = f"rank-{i}"
        walker = Walker(live_server, pid)
        walker.until(lambda p: p["kind"] != "consent")
        walker.close()
        orders[pid] = _start_order(live_server, pid)
        if len({tuple(o) for o in orders.values()}) > 1:
            break
    first = next(iter(orders))
    other = next(p for p, o in orders.items() if o != orders[first])
    tabs: dict[str, Page] = {}
    keys: dict[str, list[str]] = {}
    for pid in (first, other):
        tab, shown = _at_ranking(browser, live_server, pid)
        # the stored order, as the page shows it
        assert [label for _, label in shown] == [ROBOTS[c][0] for c in orders[pid]]
        tab.reload()
        tab.wait_for_selector("body[data-page='ranking']")
        assert _shown(tab) == shown  # and again after a reload, with the same keys
        keys[pid] = [key for key, _ in shown]
        assert not set(keys[pid]) & set(ROBOTS)  # opaque keys, no condition id
        for key, condition in zip(keys[pid], orders[pid], strict=True):  # robots' colours
            swatch = f"[data-key='{key}'] .robot-swatch"
            assert _background(tab, swatch) == _rgb(ROBOTS[condition][1])
        tabs[pid] = tab
    assert orders[first] != orders[other]
    assert not set(keys[first]) & set(keys[other])  # each participant's keys are their own

    # untouched: the page asks first, in a modal dialog; Escape goes back to the list
    tab = tabs[first]
    dialog = tab.locator("#unchanged-dialog")
    tab.click("#submit")
    expect(dialog).to_be_visible()
    expect(dialog.locator("h2")).to_have_text(
        "You have not changed the order. Is this your ranking?")
    expect(tab.locator("#unchanged-no")).to_be_focused()
    expect(tab.locator("#unchanged-order li")).to_have_text(
        [ROBOTS[c][0] for c in orders[first]])
    assert tab.evaluate("document.getElementById('unchanged-dialog').matches(':modal')")
    tab.screenshot(path=str(shots / "ranking-unchanged-dialog.png"))
    tab.keyboard.press("Escape")
    expect(dialog).to_be_hidden()
    expect(tab.locator("#ranking [data-key]").first).to_be_focused()
    assert _ranks(live_server, first) == []
    # "Let me change it" also just closes it; "Yes, submit it" sends the order as it is
    tab.click("#submit")
    tab.click("#unchanged-no")
    expect(dialog).to_be_hidden()
    tab.click("#submit")
    with next_page(tab):
        tab.click("#unchanged-yes")
    assert _ranks(live_server, first) == orders[first]
    _debrief_then_complete(tab, shots)

    # a changed order goes through without a question
    tab = tabs[other]
    tab_to(tab, f"[data-key='{keys[other][0]}']")  # the robot at the top
    tab.keyboard.press("ArrowDown")
    with next_page(tab):
        tab.click("#submit")
    assert page_kind(tab) == "debrief"
    expected = orders[other][:]
    expected[0], expected[1] = expected[1], expected[0]
    assert _ranks(live_server, other) == expected
    for tab in tabs.values():
        tab.context.close()


def test_a_refused_ranking_marks_its_rows_by_key_and_names_no_condition(
        browser: Browser, live_server: LiveServer) -> None:
    """A tampered page (the second row given the first row's key) is refused: the rows with
    that key say so, the robot left unranked (no row has its key now) is the general message,
    and nothing is stored."""
    tab, shown = _at_ranking(browser, live_server, "rank-forged")
    (first, _), (second, _) = shown[0], shown[1]
    tab.eval_on_selector(f"[data-key='{second}']", "(row, key) => { row.dataset.key = key; }",
                         first)
    tab.click("#submit")  # no longer the start order: sent without asking
    summary = tab.locator("#error-summary")
    expect(summary).to_be_visible()
    expect(tab.locator(".rank-row.has-error")).to_have_count(2)
    expect(summary).to_contain_text("appears more than once")
    expect(summary).to_contain_text("did not match the robots on this page")
    assert not any(condition in summary.inner_text() for condition in ROBOTS)
    assert page_kind(tab) == "ranking" and _ranks(live_server, "rank-forged") == []
    tab.context.close()


def _debrief_then_complete(tab: Page, shots: Path) -> None:
    """The debriefing comes after the ranking and before the completion page."""
    assert page_kind(tab) == "debrief"
    expect(tab.locator("#debrief-title")).to_have_text("What this study was about")
    paragraphs = tab.locator("#debrief-text p")
    expect(paragraphs).to_have_count(2)
    # the config's text is plain text: markup in it is shown, never run
    expect(paragraphs.first).to_have_text(
        "The robots were <b>programmed</b> to step in differently.")
    assert tab.locator("#debrief-text b").count() == 0
    tab.screenshot(path=str(shots / "debrief.png"), full_page=True)
    _back_and_forward(tab, "debrief")
    with next_page(tab):
        tab.click("#continue")
    assert page_kind(tab) == "complete"
    expect(tab.locator("#completion-code")).to_have_text("CHECKS1")
