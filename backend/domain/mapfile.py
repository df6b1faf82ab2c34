"""Map files: a small text format, one map per file, parsed and written without any I/O.

The format (also described in ``maps/README.md``)::

    # lines starting with '#' are comments; blank lines are ignored
    name = SMALL1
    notes = optional free text; repeat the key for more lines

    [terrain]       # required: B start, G goal, H hole, S slippery, F ice
    BFFF
    FHSF
    FFFH
    SFFG

    [fog]           # optional: F fog, N clear (B/G at the start/goal mean clear)
    BNNN
    NNFN
    NFFN
    FNNG

    [human_errors]  # optional: one "row, col" per line, 0-based from the top-left
    1, 2

    [robot_errors]
    0, 2

Header values (``key = value`` before the first section) are taken verbatim, so notes may
contain ``#``; inside sections a ``#`` starts a trailing comment. ``format_map_text`` writes the
canonical form, and ``parse_map_text(format_map_text(g), ...) == g`` for every valid map.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from backend.domain.errors import MapError
from backend.domain.grid import GridMap, Layout, cells_of, mask_of
from backend.domain.paths import UNREACHABLE, DistanceOracle

TERRAIN_SYMBOLS = "BGHSF"
FOG_SYMBOLS = "FNBG"
SECTIONS = ("terrain", "fog", "human_errors", "robot_errors")
HEADER_KEYS = ("name", "notes")

_TERRAIN_HINT = "use B start, G goal, H hole, S slippery, F ice"
_NAME_RE = re.compile(r"[A-Za-z0-9_.\-]+")
_CELL_RE = re.compile(r"([+-]?\d+)\s*,\s*([+-]?\d+)")
_ERROR_LABELS = {"human_errors": "human error", "robot_errors": "robot error"}


@dataclass
class _Section:
    title: str
    line: int
    rows: list[tuple[int, str]] = field(default_factory=list)  # (line number, content)


@dataclass
class _RawMap:
    name: tuple[int, str] | None = None
    notes: list[str] = field(default_factory=list)
    sections: dict[str, _Section] = field(default_factory=dict)


def check_map_name(name: str, source: str, *, line: int | None = None) -> None:
    """Map names key the map library and appear in logs, so keep them one plain token."""
    if not _NAME_RE.fullmatch(name):
        raise MapError(
            f"map name {name!r} may only use letters, digits, '_', '-' and '.' "
            "(in the header a '#' is part of the value, so put comments on their own line)",
            source=source,
            line=line,
        )


def check_reachable(grid: GridMap, source: str, *, line: int | None = None) -> int:
    """Return the true shortest path length (moves) from start to goal avoiding holes and
    slippery cells; raise MapError when there is none (the rules need such a path)."""
    lay = grid.layout
    dist = DistanceOracle(lay, max_entries=1).distances(lay.holes | grid.slippery)[lay.start]
    if dist >= UNREACHABLE:
        raise MapError(
            "the goal cannot be reached from the start without crossing a hole (H) or a "
            "slippery cell (S); open a path of ice (F)",
            source=source,
            line=line,
        )
    return dist


# --- parsing -----------------------------------------------------------------------------


def parse_map_text(text: str, *, source: str) -> GridMap:
    """Parse one map file's text. ``source`` (usually the file path) prefixes every error."""
    raw = _split(text, source)
    return _build(raw, source)


def _split(text: str, source: str) -> _RawMap:
    """First pass: sort lines into header values and section rows, checking only syntax."""
    raw = _RawMap()
    current: _Section | None = None
    for number, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        if stripped.startswith("["):
            current = _open_section(raw, stripped, number, source)
            continue
        if current is None:
            _header_line(raw, stripped, number, source)
            continue
        content = stripped.split("#", 1)[0].strip()
        if "=" in content:
            raise MapError(
                f"'key = value' lines belong in the header, before the first section; "
                f"this one is inside [{current.title}]",
                source=source,
                line=number,
            )
        current.rows.append((number, content))
    return raw


def _open_section(raw: _RawMap, stripped: str, number: int, source: str) -> _Section:
    header = stripped.split("#", 1)[0].strip()
    if not header.endswith("]"):
        raise MapError("a section header needs a closing ']', e.g. [terrain]",
                       source=source, line=number)
    title = header[1:-1].strip()
    if title not in SECTIONS:
        known = ", ".join(f"[{s}]" for s in SECTIONS)
        raise MapError(f"unknown section [{title}]; known sections: {known}",
                       source=source, line=number)
    if title in raw.sections:
        first = raw.sections[title].line
        raise MapError(f"section [{title}] appears twice (first at line {first})",
                       source=source, line=number)
    section = _Section(title, number)
    raw.sections[title] = section
    return section


def _header_line(raw: _RawMap, stripped: str, number: int, source: str) -> None:
    key, sep, value = stripped.partition("=")
    key, value = key.strip(), value.strip()
    if not sep:
        raise MapError(f"expected 'key = value' or a [section] header, got {stripped!r}",
                       source=source, line=number)
    if key == "name":
        if raw.name is not None:
            raise MapError(f"'name' is given twice (first at line {raw.name[0]})",
                           source=source, line=number)
        check_map_name(value, source, line=number)
        raw.name = (number, value)
    elif key == "notes":
        raw.notes.append(value)
    else:
        raise MapError(f"unknown key {key!r}; known keys: {', '.join(HEADER_KEYS)}",
                       source=source, line=number)


def _build(raw: _RawMap, source: str) -> GridMap:
    """Second pass: check the sections against each other and build the GridMap."""
    if raw.name is None:
        raise MapError("missing 'name = ...' line in the header", source=source)
    terrain = raw.sections.get("terrain")
    if terrain is None:
        raise MapError(f"missing [terrain] section (rows of symbols: {_TERRAIN_HINT})",
                       source=source)
    n_rows, n_cols, marks = _read_terrain(terrain, source)
    start, goal = (_single(marks, symbol, terrain, n_cols, source) for symbol in "BG")
    cells = {symbol: mask_of(c for c, _ in marks.get(symbol, [])) for symbol in "HS"}
    fog = _read_fog(raw.sections.get("fog"), n_rows, n_cols, start, goal, source)
    blocked = cells["H"] | (1 << start) | (1 << goal)
    errors = {
        title: _read_errors(raw.sections.get(title), n_rows, n_cols, blocked, cells["H"],
                            start, goal, source)
        for title in _ERROR_LABELS
    }
    try:
        grid = GridMap.build(
            name=raw.name[1], n_rows=n_rows, n_cols=n_cols, start=start, goal=goal,
            holes=cells["H"], slippery=cells["S"], fog=fog,
            human_errors=errors["human_errors"], robot_errors=errors["robot_errors"],
            notes="\n".join(raw.notes),
        )
    except MapError as exc:  # the checks above should prevent this; keep the file name
        raise MapError(exc.problem, source=source) from None
    check_reachable(grid, source, line=terrain.line)
    return grid


def _read_terrain(
    section: _Section, source: str
) -> tuple[int, int, dict[str, list[tuple[int, int]]]]:
    """Return (rows, cols, symbol -> [(cell, line)])."""
    if not section.rows:
        raise MapError(f"the [terrain] section has no rows ({_TERRAIN_HINT})",
                       source=source, line=section.line)
    first_line, first = section.rows[0]
    n_cols = len(first)
    marks: dict[str, list[tuple[int, int]]] = {}
    for row, (number, text) in enumerate(section.rows):
        for col, symbol in enumerate(text):
            if symbol not in TERRAIN_SYMBOLS:
                raise MapError(
                    f"unknown terrain symbol {symbol!r} in column {col} (cell ({row}, {col})); "
                    f"{_TERRAIN_HINT} (upper case, no spaces)",
                    source=source, line=number,
                )
            marks.setdefault(symbol, []).append((row * n_cols + col, number))
        if len(text) != n_cols:
            raise MapError(
                f"ragged rows: this row has {len(text)} cells but the first row "
                f"(line {first_line}) has {n_cols}; every row needs the same length",
                source=source, line=number,
            )
    n_rows = len(section.rows)
    if n_rows < 2 or n_cols < 2:
        raise MapError(f"a map needs at least 2 rows and 2 columns, this one is {n_rows}x{n_cols}",
                       source=source, line=section.line)
    return n_rows, n_cols, marks


def _single(
    marks: dict[str, list[tuple[int, int]]], symbol: str, section: _Section, n_cols: int,
    source: str,
) -> int:
    label = "start" if symbol == "B" else "goal"
    found = marks.get(symbol, [])
    if not found:
        raise MapError(f"no {label}: put exactly one {symbol} in [terrain]",
                       source=source, line=section.line)
    if len(found) > 1:
        (a, _), (b, line) = found[0], found[1]
        raise MapError(
            f"more than one {label} ({symbol}): cells {divmod(a, n_cols)} and "
            f"{divmod(b, n_cols)}; keep exactly one",
            source=source, line=line,
        )
    return found[0][0]


def _read_fog(
    section: _Section | None, n_rows: int, n_cols: int, start: int, goal: int, source: str
) -> int:
    if section is None:
        return 0
    if len(section.rows) != n_rows:
        raise MapError(
            f"[fog] has {len(section.rows)} rows but [terrain] has {n_rows}; "
            "give one fog row per terrain row",
            source=source, line=section.line,
        )
    fog = 0
    ends = {"B": (start, "start"), "G": (goal, "goal")}
    for row, (number, text) in enumerate(section.rows):
        if len(text) != n_cols:
            raise MapError(f"this fog row has {len(text)} cells but [terrain] rows have {n_cols}",
                           source=source, line=number)
        for col, symbol in enumerate(text):
            cell = row * n_cols + col
            if symbol not in FOG_SYMBOLS:
                raise MapError(
                    f"unknown fog symbol {symbol!r} in column {col} (cell ({row}, {col})); "
                    "use F fog or N clear (B/G only at the start/goal)",
                    source=source, line=number,
                )
            if symbol in ends and ends[symbol][0] != cell:
                where, label = ends[symbol]
                raise MapError(
                    f"fog symbol {symbol} at cell ({row}, {col}) but the {label} is at "
                    f"{divmod(where, n_cols)}; use N or F here",
                    source=source, line=number,
                )
            if symbol == "F":
                fog |= 1 << cell
    return fog


def _read_errors(
    section: _Section | None, n_rows: int, n_cols: int, blocked: int, holes: int,
    start: int, goal: int, source: str,
) -> int:
    if section is None:
        return 0
    label = _ERROR_LABELS[section.title]
    seen: dict[int, int] = {}
    for number, text in section.rows:
        match = _CELL_RE.fullmatch(text)
        if match is None:
            raise MapError(
                f"malformed {label} cell {text!r}: expected 'row, col' "
                "(two 0-based integers, e.g. '2, 5')",
                source=source, line=number,
            )
        row, col = int(match[1]), int(match[2])
        if not (0 <= row < n_rows and 0 <= col < n_cols):
            raise MapError(
                f"{label} cell ({row}, {col}) is outside the {n_rows}x{n_cols} grid "
                f"(rows 0-{n_rows - 1}, columns 0-{n_cols - 1})",
                source=source, line=number,
            )
        cell = row * n_cols + col
        if blocked >> cell & 1:
            kind = "a hole" if holes >> cell & 1 else ("the start" if cell == start else "the goal")
            raise MapError(
                f"{label} cell ({row}, {col}) is {kind}; holes, start and goal are seen "
                "correctly by everyone, so only F or S cells can be error cells",
                source=source, line=number,
            )
        if cell in seen:
            raise MapError(
                f"{label} cell ({row}, {col}) is listed twice in [{section.title}] "
                f"(first at line {seen[cell]})",
                source=source, line=number,
            )
        seen[cell] = number
    return mask_of(seen)


# --- writing -----------------------------------------------------------------------------


def format_map_text(grid: GridMap) -> str:
    """The canonical file text for ``grid``. Raises MapError for a name or notes the format
    cannot carry (parsing would not give the same map back)."""
    lay = grid.layout
    check_map_name(lay.name, lay.name)
    lines = [
        "# Frozen-Lake map; the format is described in maps/README.md",
        "# terrain: B start, G goal, H hole, S slippery, F ice | fog: F fog, N clear",
        "# error cells: row, col (0-based from the top-left)",
        f"name = {lay.name}",
    ]
    for note in grid.notes.split("\n") if grid.notes else []:
        if note.strip() != note or len(note.splitlines()) > 1:
            raise MapError(
                f"notes line {note!r} cannot be written: strip leading/trailing whitespace "
                "and use only '\\n' line breaks",
                source=lay.name,
            )
        lines.append(f"notes = {note}".rstrip())
    terrain = [
        "".join(_terrain_symbol(grid, r * lay.n_cols + c) for c in range(lay.n_cols))
        for r in range(lay.n_rows)
    ]
    fog = [
        "".join(_fog_symbol(lay, r * lay.n_cols + c) for c in range(lay.n_cols))
        for r in range(lay.n_rows)
    ]
    lines += ["", "[terrain]", *terrain, "", "[fog]", *fog]
    for title, mask in (("human_errors", grid.human_errors), ("robot_errors", grid.robot_errors)):
        lines += ["", f"[{title}]"]
        lines += [f"{r}, {c}" for r, c in (lay.coords(cell) for cell in cells_of(mask))]
    return "\n".join(lines) + "\n"


def _terrain_symbol(grid: GridMap, cell: int) -> str:
    lay = grid.layout
    if cell == lay.start:
        return "B"
    if cell == lay.goal:
        return "G"
    if lay.is_hole(cell):
        return "H"
    return "S" if grid.is_slippery(cell) else "F"


def _fog_symbol(lay: Layout, cell: int) -> str:
    if lay.fog >> cell & 1:
        return "F"
    if cell == lay.start:
        return "B"
    return "G" if cell == lay.goal else "N"
