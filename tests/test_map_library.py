"""Map files on disk: the shipped maps, the paper's data, and the loader's error reporting."""

from __future__ import annotations

import json
import random
from pathlib import Path
from typing import Any

import pytest

from backend.domain.errors import MapError
from backend.domain.generator import generate_map
from backend.domain.grid import GridMap, cells_of
from backend.domain.mapfile import check_reachable, format_map_text, parse_map_text
from backend.map_library import MAPS_DIR, load_map, load_maps, map_by_name, save_map

REPO = Path(__file__).resolve().parents[1]
PAPER_JSON = REPO.parent / "shared" / "reference" / "paper_maps.json"
PAPER_NAMES = [f"MAP{i}" for i in range(14)]
SMALL_NAMES = ["SMALL1", "SMALL2", "SMALL3", "SMALL4"]
SIMULATION_PATHS = {"MAP4": 24, "MAP5": 22, "MAP7": 22, "MAP10": 18, "MAP12": 16}


@pytest.fixture(scope="module")
def shipped() -> dict[str, GridMap]:
    return load_maps()


@pytest.fixture(scope="module")
def paper_data() -> dict[str, Any]:
    if not PAPER_JSON.is_file():
        pytest.fail(f"the paper's map data is missing: expected {PAPER_JSON} (shared/ must sit "
                    "beside the repository, as it does in CI)")
    data: dict[str, Any] = json.loads(PAPER_JSON.read_text(encoding="utf-8"))
    return data


def popcount(mask: int) -> int:
    return bin(mask).count("1")


def coords(grid: GridMap, mask: int) -> set[tuple[int, int]]:
    return {grid.layout.coords(c) for c in cells_of(mask)}


# --- the shipped maps --------------------------------------------------------------------


def test_maps_dir_is_the_repository_maps_folder() -> None:
    assert MAPS_DIR == REPO / "maps"
    assert (MAPS_DIR / "README.md").is_file()


def test_shipped_maps_are_the_paper_maps_and_the_small_ones(shipped: dict[str, GridMap]) -> None:
    assert list(shipped) == SMALL_NAMES + PAPER_NAMES  # natural file-name order
    for name in PAPER_NAMES:
        assert (MAPS_DIR / f"{name}.map").is_file()


def test_every_shipped_file_round_trips(shipped: dict[str, GridMap]) -> None:
    for path in sorted(MAPS_DIR.glob("*.map")):
        text = path.read_text(encoding="utf-8")
        grid = parse_map_text(text, source=str(path))
        canonical = format_map_text(grid)
        assert parse_map_text(canonical, source="again") == grid == shipped[grid.name]
        assert canonical == text, f"{path} is not in canonical form (re-save it with save_map)"


def test_every_shipped_goal_is_reachable(shipped: dict[str, GridMap]) -> None:
    for name, grid in shipped.items():
        assert check_reachable(grid, name) > 0


def test_paper_maps_equal_the_paper_data(
    shipped: dict[str, GridMap], paper_data: dict[str, Any]
) -> None:
    assert sorted(paper_data) == sorted(PAPER_NAMES)
    for name, data in paper_data.items():
        grid = shipped[name]
        lay = grid.layout
        assert (lay.n_rows, lay.n_cols) == (len(data["terrain"]), len(data["terrain"][0]))
        for r, (terrain_row, fog_row) in enumerate(zip(data["terrain"], data["fog"], strict=True)):
            for c, (symbol, fog) in enumerate(zip(terrain_row, fog_row, strict=True)):
                cell = lay.cell(r, c)
                where = f"{name} cell ({r}, {c})"
                assert (cell == lay.start) == (symbol == "B"), where
                assert (cell == lay.goal) == (symbol == "G"), where
                assert lay.is_hole(cell) == (symbol == "H"), where
                assert grid.is_slippery(cell) == (symbol == "S"), where
                assert bool(lay.fog >> cell & 1) == (fog == "F"), where
        assert coords(grid, grid.human_errors) == {tuple(rc) for rc in data["human_errors"]}
        assert coords(grid, grid.robot_errors) == {tuple(rc) for rc in data["robot_errors"]}
        assert popcount(grid.human_errors) == len(data["human_errors"])
        assert popcount(grid.robot_errors) == len(data["robot_errors"])


def test_simulation_maps_true_shortest_paths(shipped: dict[str, GridMap]) -> None:
    lengths = {name: check_reachable(shipped[name], name) for name in SIMULATION_PATHS}
    assert lengths == SIMULATION_PATHS


def test_simulation_maps_have_six_of_seven_human_errors_in_fog(
    shipped: dict[str, GridMap],
) -> None:
    for name in SIMULATION_PATHS:
        grid = shipped[name]
        assert popcount(grid.human_errors) == 7, name
        assert popcount(grid.human_errors & grid.layout.fog) == 6, name


def test_paper_maps_note_their_role(shipped: dict[str, GridMap]) -> None:
    assert "demo map" in shipped["MAP0"].notes
    for name in PAPER_NAMES:
        assert ("simulation maps" in shipped[name].notes) == (name in SIMULATION_PATHS), name


def test_small_maps_fit_the_demo_brief(shipped: dict[str, GridMap]) -> None:
    layouts = set()
    for name in SMALL_NAMES:
        grid = shipped[name]
        lay = grid.layout
        assert (lay.n_rows, lay.n_cols) == (4, 4), name
        assert 1 <= popcount(lay.holes) <= 3, name
        assert 1 <= popcount(grid.slippery) <= 3, name
        assert 1 <= popcount(lay.fog) <= 6, name
        assert 1 <= popcount(grid.human_errors) <= 2, name
        assert popcount(grid.robot_errors) <= 1, name
        check_reachable(grid, name)
        layouts.add((lay.start, lay.goal, lay.holes, grid.slippery))
    assert len(layouts) == len(SMALL_NAMES)


def test_map_by_name(shipped: dict[str, GridMap]) -> None:
    assert map_by_name("MAP7") == shipped["MAP7"]
    with pytest.raises(MapError, match=r"no map named 'MAP99'; available: SMALL1, "):
        map_by_name("MAP99")


# --- loading and saving ------------------------------------------------------------------


def small_map(name: str = "T") -> GridMap:
    return generate_map(rng=random.Random(1), n_rows=4, n_cols=4, n_human_errors=2,
                        n_robot_errors=1, human_errors_in_fog=0.5, name=name)


def test_save_then_load(tmp_path: Path) -> None:
    grid = small_map()
    path = tmp_path / "t.map"
    save_map(grid, path)
    assert load_map(path) == grid
    assert load_map(str(path)) == grid
    assert not list(tmp_path.glob("*.tmp"))


def test_load_errors_name_the_file_and_line(tmp_path: Path) -> None:
    path = tmp_path / "broken.map"
    path.write_text("name = B\n[terrain]\nBFX\nFFG\n", encoding="utf-8")
    with pytest.raises(MapError) as info:
        load_map(path)
    assert (info.value.source, info.value.line) == (str(path), 3)
    assert str(info.value).startswith(f"{path}:3: unknown terrain symbol 'X'")


def test_load_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "nope.map"
    with pytest.raises(MapError, match="no such map file") as info:
        load_map(path)
    assert info.value.source == str(path)


def test_load_non_utf8_file(tmp_path: Path) -> None:
    path = tmp_path / "latin.map"
    path.write_bytes(b"name = caf\xe9\n")
    with pytest.raises(MapError, match="not UTF-8"):
        load_map(path)


def test_load_accepts_a_byte_order_mark(tmp_path: Path) -> None:
    path = tmp_path / "bom.map"
    path.write_text("\ufeff" + format_map_text(small_map()), encoding="utf-8")
    assert load_map(path) == small_map()


def test_load_maps_rejects_duplicate_names(tmp_path: Path) -> None:
    save_map(small_map("SAME"), tmp_path / "a.map")
    save_map(small_map("SAME"), tmp_path / "b.map")
    with pytest.raises(MapError, match="'SAME' is already used by") as info:
        load_maps(tmp_path)
    assert info.value.source == str(tmp_path / "b.map")


def test_load_maps_ignores_other_files_and_sorts_naturally(tmp_path: Path) -> None:
    for name in ("M10", "M2", "M1"):
        save_map(small_map(name), tmp_path / f"{name}.map")
    (tmp_path / "notes.txt").write_text("not a map", encoding="utf-8")
    assert list(load_maps(tmp_path)) == ["M1", "M2", "M10"]


def test_load_maps_needs_a_directory(tmp_path: Path) -> None:
    with pytest.raises(MapError, match="not a directory") as info:
        load_maps(tmp_path / "missing")
    assert info.value.source == str(tmp_path / "missing")
    assert load_maps(tmp_path) == {}


def test_save_map_errors_name_the_path(tmp_path: Path) -> None:
    path = tmp_path / "no_such_dir" / "x.map"
    with pytest.raises(MapError, match="cannot write map file") as info:
        save_map(small_map(), path)
    assert info.value.source == str(path)
