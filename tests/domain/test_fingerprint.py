"""The key a board gives away before the first move, and its symmetric images."""

from __future__ import annotations

from backend.domain.fingerprint import visible_key, visible_keys
from backend.domain.generator import generate_map_set
from backend.domain.grid import GridMap, Layout, cells_of, mask_of
from backend.map_library import MAPS_DIR, load_maps


def transpose(grid: GridMap) -> GridMap:
    lay = grid.layout

    def t(cell: int) -> int:
        r, c = divmod(cell, lay.n_cols)
        return c * lay.n_rows + r

    def tm(mask: int) -> int:
        return mask_of(t(c) for c in cells_of(mask))

    return GridMap(layout=Layout(name="T", n_rows=lay.n_cols, n_cols=lay.n_rows,
                                 start=t(lay.start), goal=t(lay.goal), holes=tm(lay.holes),
                                 fog=tm(lay.fog)),
                   slippery=tm(grid.slippery), human_errors=tm(grid.human_errors),
                   robot_errors=tm(grid.robot_errors))


def test_a_square_map_has_eight_distinct_images_and_a_transposed_copy_matches() -> None:
    grid = load_maps(MAPS_DIR)["MAP4"]
    keys = visible_keys(grid)
    assert len(keys) == 8 and visible_key(grid) in keys
    assert visible_key(transpose(grid)) in keys


def test_a_rectangular_map_matches_its_transpose_too() -> None:
    (grid,) = generate_map_set(1, seed=5, n_rows=4, n_cols=7)
    keys = visible_keys(grid)
    assert len(keys) <= 8
    assert visible_key(transpose(grid)) in keys
    assert {k[:2] for k in keys} == {(4, 7), (7, 4)}


def test_no_two_shipped_maps_share_a_key_and_generated_maps_match_none() -> None:
    shipped = load_maps(MAPS_DIR)
    published: set[object] = set()
    for grid in shipped.values():
        assert not visible_keys(grid) & published, grid.name
        published |= visible_keys(grid)
    generated = generate_map_set(200, seed="fingerprint test")
    assert not any(visible_key(g) in published for g in generated)
