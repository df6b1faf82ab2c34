"""The experimenter's side in a real browser: sign in, watch the live participants table
update by itself, open a participant and step through a round's replay."""

from __future__ import annotations

from pathlib import Path

import httpx
from playwright.sync_api import Page, expect

from backend.bots.__main__ import main as bots_main
from backend.study.administration.accounts import DEV_PASSWORD
from tests.browser.conftest import LiveServer


def _sign_in(page: Page, server: LiveServer) -> None:
    page.goto(f"{server.url}/admin/studies/demo/participants")
    expect(page).to_have_url(f"{server.url}/admin/login?next=/admin/studies/demo/participants")
    page.fill("#username", "admin")
    page.fill("#password", "wrong password")
    page.click("button[type='submit']")
    expect(page.locator("#login-error")).to_be_visible()
    page.fill("#username", "admin")
    page.fill("#password", DEV_PASSWORD)
    page.click("button[type='submit']")
    expect(page).to_have_url(f"{server.url}/admin/studies/demo/participants")


def test_sign_in_live_table_and_replay(page: Page, live_server: LiveServer, shots: Path) -> None:
    # one complete bot participant, played through the real HTTP API
    assert bots_main(["--study", "demo", "--n", "1", "--url", live_server.url, "--seed", "11",
                      "--quiet", "--population", "static:psi=0.8,theta=beta(30,70)",
                      "--key", live_server.entry_key("demo")]) == 0
    _sign_in(page, live_server)
    rows = page.locator("#participants-body tr:not(.empty)")
    expect(rows).to_have_count(1)
    expect(rows.first).to_contain_text("completed")
    expect(rows.first).to_contain_text("bot")
    page.evaluate("() => document.body.setAttribute('data-same-document', '1')")

    # a newcomer appears without a reload
    httpx.post(f"{live_server.url}/api/v1/studies/demo/participants",
               json={"recruitment": {"PROLIFIC_PID": "live-newcomer"}}).raise_for_status()
    expect(page.locator("#participants-body")).to_contain_text("live-newcomer", timeout=15_000)
    assert page.get_attribute("body", "data-same-document") == "1"
    page.screenshot(path=str(shots / "admin-participants.png"), full_page=True)

    page.goto(f"{live_server.url}/admin")
    expect(page.locator("body")).to_contain_text("demo")
    page.screenshot(path=str(shots / "admin-dashboard.png"), full_page=True)

    # the bot's detail page, then the replay of its first main round
    page.goto(f"{live_server.url}/admin/studies/demo/participants?q=bot-11")
    page.locator("#participants-body a").first.click()
    expect(page.locator("h2#rounds-title")).to_be_visible()
    page.screenshot(path=str(shots / "admin-participant.png"), full_page=True)
    replay_links = page.locator("a[href$='/replay']")
    assert replay_links.count() == 4  # demo, practice and two main rounds
    replay_links.nth(3).click()
    page.wait_for_selector("body[data-ready='1']")
    expect(page.locator("#replay-consistent")).to_contain_text("every turn agrees")
    total = int(page.locator("#replay-slider").get_attribute("max") or 0)
    assert total >= 1
    expect(page.locator("#replay-position")).to_have_text(f"Turn 0 of {total}")
    page.keyboard.press("ArrowRight")
    expect(page.locator("#replay-position")).to_have_text(f"Turn 1 of {total}")
    assert page.get_attribute("#replay-board", "data-frame") == "1"
    expect(page.locator("#replay-step")).to_contain_text("Participant proposed")
    page.keyboard.press("End")
    expect(page.locator("#replay-position")).to_have_text(f"Turn {total} of {total}")
    # the map twice: as the participant saw it (no hidden cells) and as stored (with them)
    expect(page.locator("#replay-map-meta")).to_contain_text("shipped")
    cells = page.locator("#replay-board .cell").count()
    assert page.locator("#replay-map-seen .cell").count() == cells
    assert page.locator("#replay-map-stored .cell").count() == cells
    assert page.locator("#replay-map-seen .piece-true-slippery").count() == 0
    assert page.locator("#replay-map-stored .piece-true-slippery").count() >= 1
    page.screenshot(path=str(shots / "admin-replay.png"), full_page=True)

    page.goto(f"{live_server.url}/admin/studies/demo/results?include_bots=true")
    expect(page.locator("#reward-table")).to_be_visible()
    page.screenshot(path=str(shots / "admin-results.png"), full_page=True)
