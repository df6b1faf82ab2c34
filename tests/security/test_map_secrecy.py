"""Issue 19, "the true map can be worked out from the board": a participant who matches their
board against the published map files (mirror images included) must find nothing, and the
maps a study does play are stored, replayable and regenerate exactly from their seeds.

On the old code the shipped studies played the paper's published maps, so every main-round
board matched a file in ``maps/`` before the first move (the first test failed there)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml
from fastapi.testclient import TestClient
from sqlalchemy import create_engine, select
from sqlalchemy.orm import Session

from backend.api.app import create_app
from backend.db.models import MapSecret, Participant, Round
from backend.domain.generator import generate_map_set
from backend.domain.grid import GridMap, Layout, cells_of, mask_of
from backend.domain.mapfile import format_map_text
from backend.map_library import MAPS_DIR, load_maps, save_map
from backend.settings import Settings
from backend.study.definitions import load_study
from backend.study.definitions.map_checks import published_keys
from backend.study.definitions.sections import GeneratedMapsConfig
from backend.study.definitions.study import study_warnings
from backend.study.participation.maps import regenerate
from tests.api.admin_helpers import sign_in
from tests.api.walker import walk
from tests.dbs import BACKENDS, database_url

ROOT = Path(__file__).resolve().parents[2]


def published() -> set[Any]:
    return published_keys(load_maps(MAPS_DIR).values())


def board_key(board: dict[str, Any]) -> Any:
    return (board["rows"], board["cols"], board["start"], board["goal"],
            frozenset(board["holes"]))


def fast_copy(slug: str, folder: Path, **maps: Any) -> None:
    """The shipped study, shortened for a test: no answer hold (no waiting a second per move),
    one main round per robot and no practice rounds; optionally other ``maps:`` settings."""
    config = yaml.safe_load((ROOT / "study_config" / f"{slug}.yaml").read_text())
    for condition in config["conditions"]:
        condition.pop("min_decision_time_s", None)
    config.update(rounds_per_condition=1, practice=[])
    config.pop("attention_checks", None)  # placed after rounds this copy does not have
    if maps:
        config["maps"] = maps
    with_instruments(folder)
    (folder / f"{slug}.yaml").write_text(yaml.safe_dump(config, sort_keys=False))


def with_instruments(folder: Path) -> None:
    folder.mkdir(exist_ok=True)
    if not (folder / "instruments").exists():
        shutil.copytree(ROOT / "study_config" / "instruments", folder / "instruments")


@pytest.fixture(params=BACKENDS)
def db_url(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[str]:
    yield from database_url(request.param, tmp_path)


def make_client(db_url: str, studies: Path) -> TestClient:
    return TestClient(create_app(Settings(database_url=db_url, planner_workers=0,
                                          study_dir=studies)))


def main_boards(seen: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The first board of every main round a walk saw (before any move)."""
    return [page["board"] for page in seen
            if page.get("kind") == "round" and page.get("round_kind") == "main"]


def test_no_main_round_board_of_a_shipped_study_matches_a_published_map(
        db_url: str, tmp_path: Path) -> None:
    studies = tmp_path / "studies"
    studies.mkdir()
    fast_copy("evaluation", studies)
    public = published()
    with make_client(db_url, studies) as client:
        boards = [board for _ in range(2)
                  for board in main_boards(walk(client, "evaluation")[2])]
    assert len(boards) == 6
    matched = [b["round_id"] for b in boards if board_key(b) in public]
    assert matched == [], "main-round boards that a participant can look up in maps/"
    # every participant's maps are their own
    assert len({board_key(b) for b in boards}) == 6


def test_generated_maps_are_stored_replayable_and_regenerate_exactly(
        db_url: str, tmp_path: Path) -> None:
    studies = tmp_path / "studies"
    studies.mkdir()
    fast_copy("evaluation", studies)
    with make_client(db_url, studies) as client:
        bodies = walk(client, "evaluation")[2]
        sign_in(client)
        engine = create_engine(db_url)
        with Session(engine) as session:
            rounds = session.scalars(select(Round).order_by(Round.index)).all()
            secrets_ = session.scalars(select(MapSecret)).all()
            participant = session.scalars(select(Participant)).one()
        engine.dispose()
        assert [s.study_slug for s in secrets_] == ["evaluation"]
        assert len(secrets_[0].secret) == 64
        generated = [r for r in rounds if r.kind == "main"]
        assert len(generated) == 3
        options = GeneratedMapsConfig.model_validate({"per": "participant"})
        for round_ in generated:
            assert round_.map_source == "generated" and round_.map_seed is not None
            assert 0 <= round_.map_seed < 2**53  # exact in R's and JavaScript's numbers
            assert round_.map_name.startswith(participant.public_id[:8])
            again = regenerate(options, round_.map_name, round_.map_seed)
            assert round_.map_text is not None and round_.map_name in round_.map_text
            assert format_map_text(again) == round_.map_text
        warmups = [r for r in rounds if r.kind != "main"]
        assert {r.map_source for r in warmups} == {"shipped"}
        assert all(r.map_seed is None and r.map_text for r in warmups)
        # the admin replay draws the map as seen and as stored, and confirms the regeneration
        replayed = client.get(f"/admin/api/rounds/{generated[0].id}/replay").json()
        assert replayed["consistent"] is True
        assert replayed["map"]["regenerated"] is True
        assert replayed["map"]["text"] == generated[0].map_text
        assert replayed["map"]["as_seen"] == replayed["frames"][0]["board"]
        assert sorted(replayed["map"]["true_slippery"]) == replayed["frames"][0]["true_slippery"]
        page = client.get(f"/admin/rounds/{generated[0].id}/replay")
        assert page.status_code == 200
        for marker in ('id="replay-map-seen"', 'id="replay-map-stored"',
                       "identical to the stored map", generated[0].map_name):
            assert marker in page.text
    # nothing the participant received holds the secret, a seed or a map's name
    sent = json.dumps(bodies)
    assert secrets_[0].secret not in sent
    for round_ in generated:
        assert str(round_.map_seed) not in sent and round_.map_name not in sent


def test_a_per_study_pool_is_the_same_for_everyone_and_secret_per_study(
        db_url: str, tmp_path: Path) -> None:
    studies = tmp_path / "studies"
    studies.mkdir()
    fast_copy("evaluation", studies, generate={"per": "study", "pool_size": 3},
              assignment="random")
    with make_client(db_url, studies) as client:
        first = {board_key(b) for b in main_boards(walk(client, "evaluation")[2])}
        second = {board_key(b) for b in main_boards(walk(client, "evaluation")[2])}
    assert len(first) == 3 and first == second
    assert not first & published()
    # another database (another deployment) has another secret, so other maps
    other = tmp_path / "other"
    other.mkdir()
    with make_client(f"sqlite:///{other / 'study.db'}", studies) as client:
        elsewhere = {board_key(b) for b in main_boards(walk(client, "evaluation")[2])}
    assert len(elsewhere) == 3 and not elsewhere & first


def test_a_private_map_folder_serves_maps_outside_the_repository(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    private = tmp_path / "private-maps"
    private.mkdir()
    for grid in generate_map_set(3, seed="lab maps", name_prefix="LAB"):
        save_map(grid, private / f"{grid.name}.map")
    monkeypatch.setenv("STUDY_MAPS_DIR", str(private))
    studies = tmp_path / "studies"
    studies.mkdir()
    fast_copy("evaluation", studies, pool=[f"LAB{i}" for i in range(3)], assignment="random")
    with make_client(f"sqlite:///{tmp_path / 'study.db'}", studies) as client:
        walk(client, "evaluation")
    engine = create_engine(f"sqlite:///{tmp_path / 'study.db'}")
    with Session(engine) as session:
        sources = {r.map_name: r.map_source for r in session.scalars(select(Round))}
    engine.dispose()
    assert {sources[f"LAB{i}"] for i in range(3)} == {"private"}
    # a private map may not take a shipped map's name
    (private / "clash.map").write_text((MAPS_DIR / "MAP4.map").read_text())
    with pytest.raises(Exception, match="also a shipped map's"):
        create_app(Settings(database_url=f"sqlite:///{tmp_path / 'other.db'}",
                            planner_workers=0, study_dir=studies))


def copy_with(folder: Path, slug: str, **changes: Any) -> Path:
    config = yaml.safe_load((ROOT / "study_config" / f"{slug}.yaml").read_text())
    config.update(changes)
    with_instruments(folder)
    (folder / f"{slug}.yaml").write_text(yaml.safe_dump(config, sort_keys=False))
    return folder


PAPER_POOL = {"pool": ["MAP4", "MAP5", "MAP7", "MAP8", "MAP10", "MAP12"],
              "assignment": "random"}


def test_a_recruiting_study_on_published_maps_is_warned_about_at_start_up(
        tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    studies = copy_with(tmp_path / "studies", "evaluation", maps=PAPER_POOL)
    copy_with(studies, "demo")
    with caplog.at_level("WARNING"):
        create_app(Settings(database_url=f"sqlite:///{tmp_path / 'study.db'}",
                            planner_workers=0, study_dir=studies))
    warned = [r.getMessage() for r in caplog.records if "published maps" in r.getMessage()]
    assert len(warned) == 1, warned  # the demo allows its public maps
    assert "'evaluation'" in warned[0] and "MAP4" in warned[0] and "maps.generate" in warned[0]


@pytest.mark.parametrize("changes", [{"pilot": True}, {"open": False}])
def test_no_warning_for_a_pilot_or_a_closed_study(
        tmp_path: Path, caplog: pytest.LogCaptureFixture, changes: dict[str, Any]) -> None:
    studies = copy_with(tmp_path / "studies", "evaluation", maps=PAPER_POOL, **changes)
    with caplog.at_level("WARNING"):
        create_app(Settings(database_url=f"sqlite:///{tmp_path / 'study.db'}",
                            planner_workers=0, study_dir=studies))
    assert not [r for r in caplog.records if "published maps" in r.getMessage()]


def test_a_private_copy_of_a_published_map_is_warned_about_too(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    private = tmp_path / "private"
    private.mkdir()
    # MAP4 renamed and mirrored left to right: the board still matches the published file
    grid = load_maps(MAPS_DIR)["MAP4"]
    lay = grid.layout

    def flip(mask: int) -> list[int]:
        return [(c // lay.n_cols) * lay.n_cols + lay.n_cols - 1 - c % lay.n_cols
                for c in cells_of(mask)]

    mirrored = GridMap(
        layout=Layout(name="MIRROR", n_rows=lay.n_rows, n_cols=lay.n_cols,
                      start=flip(1 << lay.start)[0], goal=flip(1 << lay.goal)[0],
                      holes=mask_of(flip(lay.holes)), fog=mask_of(flip(lay.fog))),
        slippery=mask_of(flip(grid.slippery)), human_errors=mask_of(flip(grid.human_errors)),
        robot_errors=mask_of(flip(grid.robot_errors)))
    save_map(mirrored, private / "MIRROR.map")
    monkeypatch.setenv("STUDY_MAPS_DIR", str(private))
    pool = {"pool": ["MIRROR", "MAP5", "MAP7", "MAP8", "MAP10", "MAP12"]}
    path = copy_with(tmp_path / "studies", "evaluation", maps=pool) / "evaluation.yaml"
    warnings = [w for w in study_warnings(load_study(path)) if "published maps" in w]
    assert len(warnings) == 1 and "MIRROR" in warnings[0]


def test_validate_config_prints_the_warning(tmp_path: Path) -> None:
    studies = copy_with(tmp_path / "studies", "evaluation", maps=PAPER_POOL)
    result = subprocess.run([sys.executable, "-m", "backend", "validate-config",
                             str(studies), "--no-capacity"],
                            capture_output=True, text=True, cwd=ROOT, check=False)
    assert "published maps" in result.stdout + result.stderr, result.stdout + result.stderr


def test_the_dashboard_shows_the_warning_while_the_study_recruits(tmp_path: Path) -> None:
    studies = copy_with(tmp_path / "studies", "evaluation", maps=PAPER_POOL)
    copy_with(studies, "demo")
    with TestClient(create_app(Settings(database_url=f"sqlite:///{tmp_path / 'study.db'}",
                                        planner_workers=0, study_dir=studies))) as client:
        sign_in(client)
        page = client.get("/admin").text
    assert 'id="map-warning-evaluation"' in page and "MAP4" in page
    assert 'id="map-warning-demo"' not in page
