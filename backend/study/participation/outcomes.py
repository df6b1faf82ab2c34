"""The end pages: how each way of ending a participation is shown, with its code and redirect.

A participation ends as one of ``OUTCOMES``: completed (the completion page, from the
``completion`` block), declined consent, withdrew, or timed out (from ``outcomes:``). Each end
page says what happened and what to do next on the study's recruitment platform (Prolific's
convention: a participant who does not finish returns the submission, unless the study gives
a code for that case to paste; SONA grants credit from its own side; a plain link has nothing
to do). A study's own ``message`` replaces the default text.
"""

from __future__ import annotations

from dataclasses import dataclass

from backend.db.models import Participant
from backend.study.definitions import StudyConfig

STATUS_OUTCOME = {"completed": "completed", "declined": "declined", "withdrawn": "withdrew",
                  "timed_out": "timed_out"}

WHAT_HAPPENED = {
    "declined": "You chose not to take part. Nothing else about you has been stored.",
    "withdrew": "You have withdrawn from the study.",
    "timed_out": "This session was inactive for too long and has ended.",
}
TITLES = {"declined": "You chose not to take part", "withdrew": "You have withdrawn",
          "timed_out": "This session has ended"}
NEXT_STEP = {
    ("prolific", False): "Please return your submission on Prolific (\"Stop without "
                         "completing\"), so that your place goes to someone else.",
    ("prolific", True): "Please paste the code below on Prolific, so that the researchers can "
                        "deal with your submission.",
    ("sona", False): "You can close this page; the researchers will deal with your SONA "
                     "credit.",
    ("sona", True): "If SONA asks for it, give the code below. You can close this page.",
    ("link", False): "You can close this page.",
    ("link", True): "Please keep the code below in case you are asked for it. You can close "
                    "this page.",
}


@dataclass(frozen=True)
class EndPage:
    outcome: str
    title: str
    message: str
    code: str | None
    redirect_url: str | None


def end_page(config: StudyConfig, participant: Participant) -> EndPage:
    """The end page of an ended participation (declined, withdrawn or timed out)."""
    outcome = STATUS_OUTCOME.get(participant.status, "withdrew")
    shown = config.outcome(outcome)
    code = shown.code or None
    message = getattr(shown, "message", None) or " ".join(
        (WHAT_HAPPENED[outcome], NEXT_STEP[(config.recruitment.platform, code is not None)]))
    return EndPage(outcome, TITLES[outcome], message, code,
                   shown.redirect_for(participant.code, participant.external_id))
