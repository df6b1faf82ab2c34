"""An attention check a participant fails, as they see it: an ordinary item of the
questionnaire, and (when the study screens out at the first failure) the screened-out end
page with its code, which Back does not leave."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from playwright.sync_api import Browser, expect

from tests.browser.checks_study import Walker, rows, study_folder, take_over
from tests.browser.flow_driver import next_page, page_kind
from tests.browser.test_participant import _choose, _page_data
from tests.live_server import LiveServer, free_port, serve


@pytest.fixture(scope="module")
def live_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    folder = tmp_path_factory.mktemp("attention-server")
    studies = study_folder(folder / "studies")
    text = (studies / "checks.yaml").read_text()
    for old, new in (("fail_after: 2", "fail_after: 1"), ("on_fail: flag", "on_fail: screened_out"),
                     ("  failed_checks: {code: FAILCODE}",
                      "  failed_checks: {code: FAILCODE}\n  screened_out: {code: SCREENOUT}")):
        assert old in text
        text = text.replace(old, new)
    (studies / "checks.yaml").write_text(text)
    with serve(folder, studies, port=free_port(), planner_workers=1) as server:
        yield server


def test_a_failed_attention_check_ends_on_the_screened_out_page(
        browser: Browser, live_server: LiveServer) -> None:
    walker = Walker(live_server, "careless")
    walker.until(lambda p: p["kind"] == "questionnaire")
    walker.close()
    page = browser.new_context(viewport={"width": 1366, "height": 768}).new_page()
    take_over(page, live_server, walker)
    assert page_kind(page) == "questionnaire"
    check = page.locator("[name='attn_1']").first
    expect(check).to_be_visible()  # an item like any other, second as placed
    for item in _page_data(page)["instrument"]["items"]:  # all likert: trust and the check
        # the check asks for "Agree" (4): this participant answers "Strongly disagree"
        _choose(page, "mouse", item["id"], "1" if item["id"] == "attn_1" else "4")
    with next_page(page):
        page.locator("#submit").click()
    assert page.locator("[data-outcome]").get_attribute("data-outcome") == "screened_out"
    expect(page.locator("#completion-code")).to_have_text("SCREENOUT")
    page.go_back()
    page.wait_for_selector("body[data-page]")
    assert page.locator("[data-outcome]").get_attribute("data-outcome") == "screened_out"
    (row,) = rows(live_server, "SELECT status, checks FROM participants WHERE external_id = ?",
                  "careless")
    assert row["status"] == "screened_out" and '"failed": ["attn_1"]' in row["checks"]
