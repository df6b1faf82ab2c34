"""Parsing, validation and writing of map files (pure: texts in, GridMaps out)."""

from __future__ import annotations

import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from backend.domain.errors import MapError
from backend.domain.generator import generate_map
from backend.domain.grid import GridMap
from backend.domain.mapfile import check_reachable, format_map_text, parse_map_text

SOURCE = "maps/test.map"

# line numbers below refer to this text (line 1 is the comment)
VALID = """\
# a small test map
name = T1
notes = first line
notes = second line # not a comment

[terrain]
BFFF
FHSF
FFFH
SFFG

[fog]
BNNN
NNFN
NFFN
FNNG

[human_errors]
1, 2   # false negative
2,0

[robot_errors]
0, 2
"""


def lines_of(text: str) -> list[str]:
    return text.split("\n")


def edit(line: int, new: str | None, text: str = VALID) -> str:
    """``text`` with 1-based ``line`` replaced (or removed when ``new`` is None)."""
    rows = lines_of(text)
    if new is None:
        del rows[line - 1]
    else:
        rows[line - 1] = new
    return "\n".join(rows)


def expect_error(text: str, line: int | None, *fragments: str) -> MapError:
    with pytest.raises(MapError) as info:
        parse_map_text(text, source=SOURCE)
    err = info.value
    assert err.source == SOURCE
    assert err.line == line
    message = str(err)
    prefix = f"{SOURCE}:{line}: " if line is not None else f"{SOURCE}: "
    assert message.startswith(prefix), message
    for fragment in fragments:
        assert fragment in message, message
    return err


# --- the valid example -------------------------------------------------------------------


def test_valid_text_parses_to_the_expected_map() -> None:
    grid = parse_map_text(VALID, source=SOURCE)
    lay = grid.layout
    assert (lay.name, lay.n_rows, lay.n_cols) == ("T1", 4, 4)
    assert (lay.start, lay.goal) == (0, 15)
    assert {lay.coords(c) for c in range(16) if lay.is_hole(c)} == {(1, 1), (2, 3)}
    assert {lay.coords(c) for c in range(16) if grid.is_slippery(c)} == {(1, 2), (3, 0)}
    assert {lay.coords(c) for c in range(16) if lay.fog >> c & 1} == {
        (1, 2), (2, 1), (2, 2), (3, 0)}
    assert grid.human_errors == (1 << lay.cell(1, 2)) | (1 << lay.cell(2, 0))
    assert grid.robot_errors == 1 << lay.cell(0, 2)
    assert grid.notes == "first line\nsecond line # not a comment"
    assert check_reachable(grid, SOURCE) == 6


def test_optional_sections_default_to_empty() -> None:
    text = "name = bare\n[terrain]\nBF\nFG\n"
    grid = parse_map_text(text, source=SOURCE)
    assert (grid.layout.fog, grid.human_errors, grid.robot_errors, grid.notes) == (0, 0, 0, "")


def test_windows_line_endings_and_section_comments_are_accepted() -> None:
    text = VALID.replace("[terrain]", "[terrain]  # rows top to bottom").replace("\n", "\r\n")
    assert parse_map_text(text, source=SOURCE) == parse_map_text(VALID, source=SOURCE)


def test_fog_may_cover_start_and_goal() -> None:
    grid = parse_map_text(edit(16, "FNNF", edit(13, "FNNN")), source=SOURCE)
    assert grid.layout.fog >> grid.layout.start & 1
    assert grid.layout.fog >> grid.layout.goal & 1


def test_start_and_goal_may_be_anywhere() -> None:
    text = VALID.replace("BFFF", "GFFF").replace("SFFG", "SFFB").replace("BNNN", "GNNN")
    text = text.replace("FNNG", "FNNB")
    grid = parse_map_text(text, source=SOURCE)
    assert (grid.layout.start, grid.layout.goal) == (15, 0)


# --- one test per validation error -------------------------------------------------------


def test_unknown_terrain_symbol_names_symbol_and_column() -> None:
    expect_error(edit(8, "FHXF"), 8, "unknown terrain symbol 'X'", "column 2", "(1, 2)",
                 "B start")


def test_lower_case_symbol_is_unknown() -> None:
    expect_error(edit(8, "FhSF"), 8, "'h'", "column 1", "upper case")


def test_ragged_rows() -> None:
    expect_error(edit(9, "FFF"), 9, "ragged rows", "3 cells", "line 7", "has 4")


def test_missing_start() -> None:
    expect_error(edit(7, "FFFF"), 6, "no start", "B")


def test_duplicate_start() -> None:
    expect_error(edit(9, "FFBH"), 9, "more than one start", "(0, 0)", "(2, 2)")


def test_missing_goal() -> None:
    expect_error(edit(10, "SFFF"), 6, "no goal", "G")


def test_duplicate_goal() -> None:
    expect_error(edit(9, "GFFH"), 10, "more than one goal", "(2, 0)", "(3, 3)")


def test_missing_terrain_section() -> None:
    text = "name = T1\n\n[fog]\nBN\nNG\n"
    expect_error(text, None, "missing [terrain] section")


def test_empty_terrain_section() -> None:
    expect_error("name = T1\n[terrain]\n\n[fog]\n", 2, "[terrain] section has no rows")


def test_terrain_too_small() -> None:
    expect_error("name = T1\n[terrain]\nBFG\n", 2, "at least 2 rows and 2 columns", "1x3")


def test_fog_row_count_must_match_terrain() -> None:
    expect_error(edit(16, None), 12, "[fog] has 3 rows", "[terrain] has 4")


def test_fog_row_width_must_match_terrain() -> None:
    expect_error(edit(14, "NNFNN"), 14, "5 cells", "have 4")


def test_unknown_fog_symbol() -> None:
    expect_error(edit(15, "NFQN"), 15, "unknown fog symbol 'Q'", "column 2", "F fog or N clear")


def test_fog_start_mark_must_be_at_the_start() -> None:
    expect_error(edit(14, "NBFN"), 14, "fog symbol B at cell (1, 1)", "start is at (0, 0)")


def test_unknown_section() -> None:
    expect_error(edit(18, "[human_error]"), 18, "unknown section [human_error]",
                 "[human_errors]")


def test_duplicate_section() -> None:
    expect_error(edit(22, "[human_errors]"), 22, "[human_errors] appears twice", "line 18")


def test_unclosed_section_header() -> None:
    expect_error(edit(6, "[terrain"), 6, "closing ']'")


def test_unknown_key() -> None:
    expect_error(edit(2, "nmae = T1"), 2, "unknown key 'nmae'", "name, notes")


def test_missing_name() -> None:
    expect_error(edit(2, None), None, "missing 'name = ...'")


def test_duplicate_name() -> None:
    expect_error(edit(3, "name = T2"), 3, "'name' is given twice", "line 2")


def test_bad_name_with_trailing_comment() -> None:
    expect_error(edit(2, "name = T1  # first map"), 2, "may only use letters", "own line")


def test_header_line_without_equals() -> None:
    expect_error(edit(3, "just some words"), 3, "expected 'key = value'")


def test_key_value_inside_a_section() -> None:
    expect_error(edit(20, "name = X"), 20, "belong in the header", "[human_errors]")


@pytest.mark.parametrize("bad", ["1 2", "1, 2, 3", "one, two", "1,", "(1, 2)"])
def test_malformed_error_cell_line(bad: str) -> None:
    expect_error(edit(20, bad), 20, "malformed human error cell", "'row, col'")


@pytest.mark.parametrize("cell", ["4, 0", "0, 4", "-1, 2"])
def test_error_cell_outside_the_grid(cell: str) -> None:
    expect_error(edit(23, cell), 23, "robot error cell", "outside the 4x4 grid")


@pytest.mark.parametrize(
    ("cell", "kind"), [("1, 1", "a hole"), ("0, 0", "the start"), ("3, 3", "the goal")]
)
def test_error_cell_on_hole_start_or_goal(cell: str, kind: str) -> None:
    expect_error(edit(20, cell), 20, f"is {kind}", "only F or S cells")


def test_duplicate_error_cell() -> None:
    expect_error(edit(20, "1,2"), 20, "(1, 2) is listed twice", "line 19")


def test_same_cell_may_be_a_human_and_a_robot_error() -> None:
    grid = parse_map_text(edit(23, "1, 2"), source=SOURCE)
    assert grid.human_errors & grid.robot_errors


def test_goal_unreachable_on_the_true_map() -> None:
    # (2,2) slippery and (2,3) hole wall off the goal with (3,2) slippery
    text = edit(9, "FFSH", edit(10, "SFSG"))
    text = text.replace("1, 2   # false negative", "2, 2")
    expect_error(text, 6, "goal cannot be reached", "open a path")


def test_check_reachable_counts_moves_and_raises_with_source() -> None:
    grid = GridMap.build(name="wall", n_rows=2, n_cols=3, start=0, goal=2,
                         holes=1 << 1, slippery=1 << 4)
    with pytest.raises(MapError, match=r"^somewhere:7: the goal cannot be reached"):
        check_reachable(grid, "somewhere", line=7)
    open_grid = GridMap.build(name="open", n_rows=2, n_cols=3, start=0, goal=2,
                              holes=0, slippery=0)
    assert check_reachable(open_grid, "x") == 2


# --- writing -----------------------------------------------------------------------------


def test_format_is_canonical_and_round_trips() -> None:
    grid = parse_map_text(VALID, source=SOURCE)
    text = format_map_text(grid)
    assert parse_map_text(text, source="again") == grid
    assert format_map_text(parse_map_text(text, source="again")) == text
    assert "[robot_errors]\n0, 2\n" in text
    assert "notes = second line # not a comment\n" in text


def test_format_keeps_empty_note_lines() -> None:
    grid = parse_map_text(VALID, source=SOURCE)
    for notes in ("", "a\n\nb", "\n"):
        changed = GridMap(layout=grid.layout, slippery=grid.slippery, notes=notes)
        assert parse_map_text(format_map_text(changed), source="x") == changed


@pytest.mark.parametrize("notes", [" padded", "trailing ", "a\r\nb", "a\x0bb"])
def test_format_rejects_notes_it_cannot_round_trip(notes: str) -> None:
    grid = parse_map_text(VALID, source=SOURCE)
    with pytest.raises(MapError, match="cannot be written"):
        format_map_text(GridMap(layout=grid.layout, slippery=grid.slippery, notes=notes))


def test_format_rejects_bad_names() -> None:
    grid = GridMap.build(name="has space", n_rows=2, n_cols=2, start=0, goal=3, holes=0,
                         slippery=0)
    with pytest.raises(MapError, match="may only use letters"):
        format_map_text(grid)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32), rows=st.integers(3, 9), cols=st.integers(3, 9))
def test_generated_maps_round_trip(seed: int, rows: int, cols: int) -> None:
    grid = generate_map(rng=random.Random(seed), n_rows=rows, n_cols=cols, n_human_errors=2,
                        n_robot_errors=1, human_errors_in_fog=0.5, name=f"R{seed}")
    text = format_map_text(grid)
    assert parse_map_text(text, source="gen") == grid
    assert format_map_text(parse_map_text(text, source="gen")) == text
