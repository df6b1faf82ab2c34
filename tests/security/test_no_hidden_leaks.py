"""Nothing a participant receives tells them a cell's true slipperiness before they have
learnt it, what the robot believes, or which map they are on.

Every reply of ``/api/v1/*`` and every ``/play`` page seen while two careful participants
(two counterbalance cells) walk a study (``tests/api/walker.py``) is recorded and scanned, for
each study this project ships: the demo, the paper's data-collection study (five heuristic
styles) and its evaluation study (heuristic, Bayes-POMCP and adversarial Bayes-POMCP on 8x8
maps). The evaluation study's planners are given a small search budget and no minimum decision
time here (what a robot decides does not change what a reply may contain; the full budget
takes minutes per walk). The scan looks for keys that name hidden things, for map names
anywhere in the text, and for values: any list of cells equal to the true slippery set or the
robot's believed set, and any true slippery cell the participant is shown as believing without
having learnt it."""

from __future__ import annotations

import json
import re
import shutil
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import pytest
import yaml
from fastapi.testclient import TestClient
from httpx import Response
from sqlalchemy import select

from backend.api.app import create_app
from backend.db.models import Round
from backend.domain import Game, RoundParams, WorldState
from backend.domain.grid import cells_of
from backend.map_library import load_maps
from backend.settings import Settings
from backend.study.decisions.engine import grid_for
from tests.api.test_flow import HIDDEN_KEYS, keys_of
from tests.api.walker import walk

EXTRA_HIDDEN_KEYS = {"truth", "robot_perceived", "robot_seen", "human_seen", "robot_view",
                     "map_file", "layout_name"}
# public layout facts and the participant's own path: their values may equal anything
PUBLIC_CELL_KEYS = {"holes", "fog", "visited", "start", "goal", "position"}
MAP_NAME = re.compile(r"\b(?:SMALL|MAP)\d+\b", re.IGNORECASE)


class RecordingClient(TestClient):
    """A test client that keeps every participant-facing reply and, after each step the
    participant takes over the API, also loads ``/play`` as the browser would."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.replies: list[Response] = []

    def request(self, method: str, url: Any, *args: Any, **kwargs: Any) -> Response:
        reply = super().request(method, url, *args, **kwargs)
        path = reply.request.url.path
        if path.startswith("/api/v1/") or path == "/play":
            self.replies.append(reply)
        if path.startswith("/api/v1/") and method.upper() == "POST":
            self.replies.append(super().request("GET", "/play"))
        return reply


class PageData(HTMLParser):
    """The JSON data blocks and every attribute of a server-rendered page."""

    def __init__(self) -> None:
        super().__init__()
        self.blocks: list[Any] = []
        self.attributes: list[tuple[str, str]] = []
        self._in_data = False

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.attributes.extend((name, value or "") for name, value in attrs)
        self._in_data = tag == "script" and dict(attrs).get("type") == "application/json"

    def handle_endtag(self, tag: str) -> None:
        self._in_data = False

    def handle_data(self, data: str) -> None:
        if self._in_data:
            self.blocks.append(json.loads(data))


def cell_lists(value: Any, key: str = "") -> list[tuple[str, list[int]]]:
    """Every list of integers in ``value`` with the key it sits under."""
    if isinstance(value, dict):
        return [found for k, v in value.items() for found in cell_lists(v, k)]
    if isinstance(value, list):
        if value and all(isinstance(v, int) and not isinstance(v, bool) for v in value):
            return [(key, value)]
        return [found for v in value for found in cell_lists(v, key)]
    return []


def boards(value: Any) -> list[dict[str, Any]]:
    if isinstance(value, dict):
        found = [value] if "round_id" in value and "believed_slippery" in value else []
        return found + [b for v in value.values() for b in boards(v)]
    if isinstance(value, list):
        return [b for v in value for b in boards(v)]
    return []


def payloads(replies: list[Response]) -> list[tuple[str, Any]]:
    """(where, JSON payload) for every JSON reply and every data block of every page."""
    found: list[tuple[str, Any]] = []
    for reply in replies:
        where = f"{reply.request.method} {reply.request.url.path}"
        if reply.headers.get("content-type", "").startswith("application/json"):
            found.append((where, reply.json()))
        elif "text/html" in reply.headers.get("content-type", ""):
            page = PageData()
            page.feed(reply.text)
            found.extend((where, block) for block in page.blocks)
            for name, value in page.attributes:
                assert not MAP_NAME.search(value), (where, name, value)
                assert not any(hidden in name for hidden in ("slippery", "belief", "map")), (
                    where, name)
    return found


SHIPPED_STUDIES = ("demo", "data_collection", "evaluation")
SMALL_SEARCH = {"n_sims": 20, "max_time_s": 0.05}


def quick_study_dir(folder: Path) -> Path:
    """A copy of ``study_config/`` whose planners search briefly and answer at once."""
    target = folder / "study_config"
    shutil.copytree(Settings().study_dir, target)
    for path in target.glob("*.yaml"):
        study = yaml.safe_load(path.read_text())
        for condition in study["conditions"]:
            condition.pop("min_decision_time_s", None)
            if "planner" in condition:
                condition["planner"] = {**condition["planner"], **SMALL_SEARCH}
        path.write_text(yaml.safe_dump(study, sort_keys=False))
    return target


@pytest.fixture(scope="module")
def study_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return quick_study_dir(tmp_path_factory.mktemp("leaks"))


@pytest.fixture
def recording(tmp_path: Path, study_dir: Path) -> Any:
    settings = Settings(database_url=f"sqlite:///{tmp_path / 'study.db'}", planner_workers=0,
                        study_dir=study_dir)
    with RecordingClient(create_app(settings)) as client:
        yield client


def test_the_scan_catches_leaks() -> None:
    assert MAP_NAME.search('{"note": "you are on map3"}')
    assert not MAP_NAME.search('{"note": "the map shows 3 holes"}')
    assert cell_lists({"a": {"true_slippery": [3, 5]}, "holes": [1]}) == [
        ("true_slippery", [3, 5]), ("holes", [1])]
    assert keys_of({"board": {"robot_believed": []}}) & HIDDEN_KEYS


def test_the_quick_copy_changes_only_the_search_budget(study_dir: Path) -> None:
    shipped = {path.name for path in Settings().study_dir.glob("*.yaml")}
    assert {f"{slug}.yaml" for slug in SHIPPED_STUDIES} == shipped
    planners = [condition["planner"]
                for path in study_dir.glob("*.yaml")
                for condition in yaml.safe_load(path.read_text())["conditions"]
                if "planner" in condition]
    assert len(planners) >= 3
    assert all(planner.items() >= SMALL_SEARCH.items() for planner in planners)


@pytest.mark.parametrize("slug", SHIPPED_STUDIES)
def test_no_reply_reveals_hidden_cells_or_maps(recording: RecordingClient, slug: str) -> None:
    walk(recording, slug)
    walk(recording, slug)  # the second participant gets another counterbalance cell
    config = recording.app.state.study.studies[slug].config  # type: ignore[attr-defined]
    replies = recording.replies
    assert any(r.request.url.path == "/play" and "text/html" in r.headers["content-type"]
               for r in replies)
    for reply in replies:
        where = f"{reply.request.method} {reply.request.url.path}"
        assert not MAP_NAME.search(reply.text), (where, MAP_NAME.findall(reply.text))
    with recording.app.state.study.sessions() as session:  # type: ignore[attr-defined]
        rounds = {r.id: r for r in session.scalars(select(Round))}
    assert rounds, "the walk played no round"
    names = set(load_maps())
    generated = {r.map_name for r in rounds.values() if r.map_source == "generated"}
    assert {r.map_name for r in rounds.values()} - generated <= names
    for reply in replies:  # nor the name of a generated map
        assert not any(name in reply.text for name in generated), reply.request.url.path
    robots = {condition.policy for condition in config.conditions}
    assert robots <= {r.policy for r in rounds.values()}, "every robot should have played"
    shown_boards = 0
    for where, payload in payloads(replies):
        leaked = keys_of(payload) & (HIDDEN_KEYS | EXTRA_HIDDEN_KEYS)
        assert not leaked, (where, leaked)
        for board in boards(payload):
            shown_boards += 1
            round_ = rounds[board["round_id"]]
            game = Game(grid_for(round_.map_name, round_.map_text), RoundParams(**round_.rules))
            final = WorldState(*round_.world)
            learnt = game.human_believed(final)
            # a true slippery cell the participant had not learnt by the end of the round
            # can never have been shown as believed (their knowledge of the truth only grows)
            unknown_truth = set(cells_of(game.grid.slippery & ~learnt))
            assert not unknown_truth & set(board["believed_slippery"]), (where, board)
            secrets = {"true slippery set": game.grid.slippery,
                       "robot's believed set": game.robot_believed(final),
                       "robot's perception": game.grid.robot_perceived_slippery}
            for key, cells in cell_lists(payload):
                if key in PUBLIC_CELL_KEYS:
                    continue
                for label, secret in secrets.items():
                    if secret & ~learnt:  # only a secret while it holds an unlearnt cell
                        assert set(cells) != set(cells_of(secret)), (where, key, label)
    assert shown_boards > len(rounds)  # boards were really scanned, mid-round too
