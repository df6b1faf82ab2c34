"""The study's ``rules.cede_after_*`` flags reach every round a participant plays, and the
instructions tell the participant about them only when the study enforces them."""

from __future__ import annotations

import re
import shutil
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import select

from backend.api.app import create_app
from backend.db.models import Round
from backend.settings import Settings
from backend.study.participation.game import game_for
from tests.api.test_flow import sessions
from tests.api.walker import answer_page, valid_answers

CEDES = re.compile(r'<p id="how-robot-cedes">(.*?)</p>', re.S)
DEMO_RULES = ("  cede_after_interruption: true", "  cede_after_detection: true")


def _demo_with(settings: Settings, tmp_path: Path, *, interruption: bool,
               detection: bool) -> Settings:
    """The shipped studies, with the demo study's two flags set as given."""
    study_dir = tmp_path / "studies"
    shutil.copytree(settings.study_dir, study_dir)
    demo = study_dir / "demo.yaml"
    text = demo.read_text()
    assert all(line in text for line in DEMO_RULES)  # the shipped file spells them out
    for line, value in zip(DEMO_RULES, (interruption, detection), strict=True):
        text = text.replace(line, line.replace("true", "true" if value else "false"))
    demo.write_text(text)
    return settings.model_copy(update={"study_dir": study_dir})


def _instructions_and_first_round(client: TestClient) -> tuple[str | None, Any]:
    """Enter with a session cookie, read the instructions page, and start the first round;
    the cede sentence (whitespace collapsed, or None) and the stored round."""
    token = client.post("/api/v1/studies/demo/participants", json={"recruitment": {}}).json()
    client.get(f"/resume/{token['token']}", follow_redirects=False)  # sets the cookie
    page = client.post("/api/v1/me/consent", json={"agree": True}).json()
    while page["kind"] == "questionnaire":
        page = client.post(f"/api/v1/me/questionnaires/{page['instrument']['id']}",
                           json={"answers": valid_answers(page["instrument"])}).json()
    assert page["kind"] == "instructions"
    html = client.get("/play")
    assert html.status_code == 200 and "What the robot may do" in html.text
    found = CEDES.search(html.text)
    while page["kind"] != "round":  # the demo round comes after the instructions and checks
        page = answer_page(client, page, {})
    board = page["board"]
    with sessions(client)() as session:
        round_ = session.scalars(select(Round).where(Round.id == board["round_id"])).one()
        session.expunge(round_)
    return (" ".join(found.group(1).split()) if found else None), round_


def test_the_papers_rules_are_stored_with_the_round_and_explained(client: TestClient) -> None:
    sentence, round_ = _instructions_and_first_round(client)
    assert sentence == ("After the robot stops a move, or after a sensor check, your next "
                        "move is always your own: the robot will not step in on it.")
    assert round_.rules["cede_after_interruption"] is True
    assert round_.rules["cede_after_detection"] is True
    params = game_for(round_).params
    assert params.cede_after_interruption and params.cede_after_detection


@pytest.mark.parametrize(("interruption", "detection", "expected"), [
    (False, False, None),
    (True, False, "After the robot stops a move, your next move is always your own: the robot "
                  "will not step in on it."),
    (False, True, "After a sensor check, your next move is always your own: the robot will "
                  "not step in on it."),
])
def test_rules_turned_off_reach_the_round_and_leave_the_instructions(
        settings: Settings, tmp_path: Path, interruption: bool, detection: bool,
        expected: str | None) -> None:
    changed = _demo_with(settings, tmp_path, interruption=interruption, detection=detection)
    with TestClient(create_app(changed)) as client:
        sentence, round_ = _instructions_and_first_round(client)
    assert sentence == expected
    assert round_.rules["cede_after_interruption"] is interruption
    assert round_.rules["cede_after_detection"] is detection
    params = game_for(round_).params
    assert (params.cede_after_interruption, params.cede_after_detection) == (interruption,
                                                                             detection)
