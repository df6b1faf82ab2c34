"""Nothing a participant receives names a robot's condition, policy, style or planner settings
(issue 19). The evaluation study's robots are a heuristic, Bayes-POMCP and an adversarial
Bayes-POMCP: an id such as ``adv_bayes_pomcp`` in a page would tell a participant which robot
was built to mislead them.

Two participants (two counterbalance cells) walk the evaluation study over the HTTP API, each
step also loading ``/play`` as the browser does. On the ranking page each first sends what a
curious or careless participant might: one robot left out, one twice, an unknown key and the
condition ids themselves. Every reply body (JSON or HTML), the welcome and withdrawal pages and
every participant script are scanned for the condition ids, policy and style names as whole
words, and every JSON object for keys that name settings. The robot's action names
(``no_assist``, ``take_control_explain``, ...) are public: every turn reply says what the robot
did, and the styles are named after them."""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
from sqlalchemy import select

from backend.api.app import create_app
from backend.db.models import Participant, QuestionnaireResponse
from backend.domain.actions import RobotAction
from backend.settings import Settings
from backend.study.definitions import StudyConfig
from tests.api.test_flow import HIDDEN_KEYS, keys_of
from tests.api.walker import answer_page, play_round
from tests.security.test_no_hidden_leaks import RecordingClient, quick_study_dir

SLUG = "evaluation"
PUBLIC_ACTIONS = {action.name.lower() for action in RobotAction}
SCRIPTS = Path(__file__).resolve().parents[2] / "frontend" / "static" / "js"


def hidden_names(config: StudyConfig) -> set[str]:
    """Every condition id, policy and style of the study's robots that is not also the name
    of an action the participant sees the robot take."""
    robots = (*config.conditions, *config.inline_conditions)
    names = {name for c in robots for name in (c.id, c.policy, c.style) if name}
    return names - PUBLIC_ACTIONS


def setting_keys(config: StudyConfig) -> set[str]:
    """The names of a condition's settings (``n_sims``, ``world_model``, ...) as JSON keys."""
    dumped = [c.model_dump() for c in (*config.conditions, *config.inline_conditions)]
    planner = {key for d in dumped if isinstance(d.get("planner"), dict) for key in d["planner"]}
    return ({key for d in dumped for key in d} | planner | HIDDEN_KEYS | {"condition_id"}) - {
        "id", "label", "colour"}


def name_pattern(names: set[str]) -> re.Pattern[str]:
    words = "|".join(sorted(map(re.escape, names), key=len, reverse=True))
    return re.compile(rf"(?<![a-z0-9_])(?:{words})(?![a-z0-9_])", re.IGNORECASE)


@dataclass
class Walked:
    client: RecordingClient
    config: StudyConfig
    ranking_pages: list[dict[str, Any]] = field(default_factory=list)
    bad_rankings: list[tuple[list[str], Any]] = field(default_factory=list)
    extra_pages: list[Any] = field(default_factory=list)  # welcome and withdrawal pages


def try_bad_rankings(walked: Walked, page: dict[str, Any], headers: dict[str, str]) -> None:
    """What a participant might send before a real ranking: each must be refused."""
    keys = [robot["key"] for robot in page["conditions"]]
    ids = [c.id for c in walked.config.conditions]
    for ranking in (keys[:-1], [keys[0], *keys[:-1]], [*keys[:-1], "r0000000000000000"],
                    ids, [*keys[:-1], ids[0]]):
        reply = walked.client.post("/api/v1/me/ranking", headers=headers,
                                   json={"ranking": ranking, "confirm_unchanged": True})
        walked.bad_rankings.append((ranking, reply))


def walk_one(walked: Walked) -> None:
    client = walked.client
    walked.extra_pages.append(client.get(f"/study/{SLUG}"))
    entry = client.post(f"/api/v1/studies/{SLUG}/participants",
                        json={"recruitment": {"PROLIFIC_PID": f"cond-{len(walked.ranking_pages)}"}})
    assert entry.status_code == 201, entry.text
    headers = {"Authorization": f"Bearer {entry.json()['token']}"}
    page = entry.json()["page"]
    for _ in range(200):
        if page["kind"] == "complete":
            return
        if page["kind"] == "round":
            play_round(client, page, headers)
            assert client.post("/api/v1/me/round", headers=headers).status_code == 200
            page = client.post("/api/v1/me/continue", headers=headers).json()
            continue
        if page["kind"] == "ranking":
            walked.extra_pages.append(client.get("/withdraw"))  # its cookie: the /play session
            walked.ranking_pages.append(page)
            try_bad_rankings(walked, page, headers)
        page = answer_page(client, page, headers)  # the ranking: the start order reversed
    raise AssertionError("the study never completed")


@pytest.fixture(scope="module")
def walked(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Walked]:
    folder = tmp_path_factory.mktemp("condition_ids")
    settings = Settings(database_url=f"sqlite:///{folder / 'study.db'}", planner_workers=0,
                        study_dir=quick_study_dir(folder))
    with RecordingClient(create_app(settings)) as client:
        config = client.app.state.study.studies[SLUG].config  # type: ignore[attr-defined]
        result = Walked(client, config)
        walk_one(result)
        walk_one(result)  # the second participant gets another counterbalance cell
        yield result


def test_the_scan_finds_the_names_as_whole_words(walked: Walked) -> None:
    names = hidden_names(walked.config)
    assert {"heuristic", "bayes_pomcp", "adv_bayes_pomcp", "demo_robot"} <= names
    assert not names & {"take_control_explain", "no_assist"}  # actions every reply may name
    pattern = name_pattern(names)
    assert pattern.findall('{"id": "adv_bayes_pomcp"}') == ["adv_bayes_pomcp"]
    assert pattern.search('<li data-condition="Heuristic">')
    assert not pattern.search("heuristics bayes_pomcp_x robot_action")
    assert {"n_sims", "world_model", "policy", "style", "condition_id"} <= setting_keys(
        walked.config)


def test_no_participant_reply_names_a_condition_policy_or_style(walked: Walked) -> None:
    pattern = name_pattern(hidden_names(walked.config))
    forbidden_keys = setting_keys(walked.config)
    replies = [*walked.client.replies, *walked.extra_pages]
    assert any(r.request.url.path == "/play" and r.text.count('data-page="ranking"')
               for r in replies), "the ranking page was never rendered"
    for reply in replies:
        where = f"{reply.request.method} {reply.request.url.path} ({reply.status_code})"
        assert not pattern.search(reply.text), (where, pattern.findall(reply.text))
        if reply.headers.get("content-type", "").startswith("application/json"):
            assert not keys_of(reply.json()) & forbidden_keys, (where, keys_of(reply.json()))
    scripts = sorted(SCRIPTS.glob("*.js"))
    assert any(s.name == "ranking.js" for s in scripts)
    for script in scripts:
        served = walked.client.get(f"/static/js/{script.name}")
        assert served.status_code == 200
        assert not pattern.search(served.text), (script.name, pattern.findall(served.text))


def test_bad_rankings_are_refused_without_naming_a_robot_they_did_not_send(
        walked: Walked) -> None:
    assert len(walked.bad_rankings) == 10
    for (ranking, reply), page in zip(walked.bad_rankings,
                                      [p for p in walked.ranking_pages for _ in range(5)],
                                      strict=True):
        assert reply.status_code == 422, (ranking, reply.text)
        keys = {robot["key"] for robot in page["conditions"]}
        detail = reply.json()["detail"]
        # the page's own keys (so the browser can mark the row) and the list as a whole
        assert detail and set(detail) <= keys | {"ranking"}, detail


def test_each_participant_has_keys_of_their_own_and_the_ranking_stores_condition_ids(
        walked: Walked) -> None:
    first, second = ({robot["key"] for robot in page["conditions"]}
                     for page in walked.ranking_pages)
    assert len(first) == len(second) == len(walked.config.conditions)
    assert not first & second
    by_label = {c.label: c.id for c in walked.config.conditions}
    with walked.client.app.state.study.sessions() as session:  # type: ignore[attr-defined]
        people = session.scalars(select(Participant).order_by(Participant.id)).all()
        for person, page in zip(people, walked.ranking_pages, strict=True):
            stored = session.execute(
                select(QuestionnaireResponse.item_id, QuestionnaireResponse.numeric)
                .where(QuestionnaireResponse.participant_id == person.id,
                       QuestionnaireResponse.instrument == "ranking")
                .order_by(QuestionnaireResponse.numeric)).all()
            sent = [by_label[robot["label"]] for robot in page["conditions"]][::-1]
            assert [tuple(row) for row in stored] == [
                (condition, float(rank)) for rank, condition in enumerate(sent, start=1)]
            start = next(p for p in person.plan if p["kind"] == "ranking")["conditions"]
            assert sent == start[::-1]  # the page showed the robots in the start order
