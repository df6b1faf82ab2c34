"""Every way a participation ends has its own page, code and redirect (issue 17): the
``outcomes:`` block is validated like the rest of a study, and the end page says what to do
on the study's recruitment platform."""

from __future__ import annotations

from typing import Any

import pytest

from backend.db.models import Participant
from backend.study.participation.outcomes import NEXT_STEP, end_page
from tests.study.definitions.test_config import parse, the_problem, variant


def participant(status: str, external_id: str | None = "5f0c-pid") -> Participant:
    return Participant(status=status, code="K7QX2M", external_id=external_id)


def with_outcomes(platform: str, outcomes: dict[str, Any]) -> str:
    def change(d: dict[str, Any]) -> None:
        d["recruitment"] = {"params": ["PROLIFIC_PID"], "participant_id_param": "PROLIFIC_PID",
                            "platform": platform}
        d["outcomes"] = outcomes
    return variant(change)


def test_each_outcome_has_its_own_code_message_and_redirect() -> None:
    config = parse(with_outcomes("prolific", {
        "declined": {"code": "NOCONSENT",
                     "redirect_url": "https://app.prolific.com/submissions/complete?cc="
                                     "{completion_code}"},
        "withdrew": {"code": "WITHDREW", "message": "Thanks all the same."},
        "timed_out": {"redirect_url": "https://example.org/t?pid={recruitment_id}"
                                      "&ref={participant_code}"}}))
    declined = end_page(config, participant("declined"))
    assert (declined.outcome, declined.code) == ("declined", "NOCONSENT")
    assert declined.redirect_url == "https://app.prolific.com/submissions/complete?cc=NOCONSENT"
    assert declined.message.startswith("You chose not to take part.")
    assert NEXT_STEP[("prolific", True)] in declined.message  # paste the code on Prolific
    withdrew = end_page(config, participant("withdrawn"))
    assert (withdrew.outcome, withdrew.code, withdrew.message) == (
        "withdrew", "WITHDREW", "Thanks all the same.")
    assert withdrew.redirect_url is None
    timed = end_page(config, participant("timed_out", external_id="a b&c"))
    assert timed.code is None and "return your submission on Prolific" in timed.message
    assert timed.redirect_url == "https://example.org/t?pid=a%20b%26c&ref=K7QX2M"


@pytest.mark.parametrize(("platform", "needle"), [
    ("prolific", "return your submission on Prolific"), ("sona", "SONA credit"),
    ("link", "You can close this page.")])
def test_without_a_code_the_end_page_says_what_to_do_on_the_platform(
        platform: str, needle: str) -> None:
    config = parse(with_outcomes(platform, {}))
    for status in ("declined", "withdrawn", "timed_out"):
        page = end_page(config, participant(status))
        assert needle in page.message and page.code is None and page.redirect_url is None


def test_the_completion_redirect_fills_the_recruitment_id() -> None:
    config = parse(variant(lambda d: d.update(completion={
        "code": "DONE1", "redirect_url": "https://x.sona-systems.com/webstudy_credit.aspx?"
                                         "credit_token=abc&survey_code={recruitment_id}"})))
    assert config.completion.redirect_for("K7QX2M", "12345") == (
        "https://x.sona-systems.com/webstudy_credit.aspx?credit_token=abc&survey_code=12345")
    assert config.outcome("completed") is config.completion


@pytest.mark.parametrize(("outcomes", "field"), [
    ({"declined": {"redirect_url": "https://p.org/?x={name}"}}, "outcomes.declined.redirect_url"),
    ({"withdrew": {"redirect_url": "ftp://p.org/"}}, "outcomes.withdrew.redirect_url"),
    ({"screened": {"code": "X"}}, "outcomes.screened"),
    ({"declined": {"code": "no spaces"}}, "outcomes.declined.code"),
])
def test_a_bad_outcome_is_refused_with_its_field(outcomes: dict[str, Any], field: str) -> None:
    the_problem(with_outcomes("prolific", outcomes), field)


def test_an_unknown_platform_is_refused() -> None:
    the_problem(with_outcomes("mturk", {}), "recruitment.platform")
