"""Map files on disk: load one, load a folder, find a map by name, save one.

Parsing and validation live in the pure ``backend.domain.mapfile``; this module only adds the
file I/O, so every error is a ``MapError`` whose source is the file path.
"""

from __future__ import annotations

import contextlib
import os
import re
from dataclasses import dataclass
from pathlib import Path

from backend.domain.errors import MapError
from backend.domain.grid import GridMap
from backend.domain.mapfile import format_map_text, parse_map_text

MAPS_DIR = Path(__file__).resolve().parent.parent / "maps"
"""The repository's ``maps/`` folder (the paper's maps and the small demo maps)."""

MAP_SUFFIX = ".map"

PathArg = str | os.PathLike[str]


def load_map(path: PathArg) -> GridMap:
    """Read and parse one map file."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8-sig")  # tolerate a BOM from Windows editors
    except FileNotFoundError:
        raise MapError("no such map file", source=str(p)) from None
    except UnicodeDecodeError as exc:
        raise MapError(f"not UTF-8 text ({exc.reason} at byte {exc.start})",
                       source=str(p)) from None
    except OSError as exc:
        raise MapError(f"cannot read map file: {exc.strerror or exc}", source=str(p)) from None
    return parse_map_text(text, source=str(p))


def load_maps(directory: PathArg = MAPS_DIR) -> dict[str, GridMap]:
    """Every ``*.map`` file in ``directory`` keyed by map name, in natural file-name order
    (MAP2 before MAP10). Two files with the same map name are an error: a name must pick one
    map unambiguously."""
    folder = Path(directory)
    if not folder.is_dir():
        raise MapError("not a directory of map files", source=str(folder))
    maps: dict[str, GridMap] = {}
    origin: dict[str, Path] = {}
    paths = sorted(folder.glob(f"*{MAP_SUFFIX}"), key=lambda p: _natural_key(p.name))
    for path in paths:
        if not path.is_file():
            continue
        grid = load_map(path)
        if grid.name in maps:
            raise MapError(
                f"map name {grid.name!r} is already used by {origin[grid.name]}; "
                "give each map file a unique name",
                source=str(path),
            )
        maps[grid.name] = grid
        origin[grid.name] = path
    return maps


def map_by_name(name: str, directory: PathArg = MAPS_DIR) -> GridMap:
    """The map called ``name`` in ``directory``. Reads the folder each call, so edits to the
    files are picked up without a restart."""
    maps = load_maps(directory)
    try:
        return maps[name]
    except KeyError:
        available = ", ".join(maps) or "none"
        raise MapError(f"no map named {name!r}; available: {available}",
                       source=str(directory)) from None


PRIVATE_MAPS_ENV = "STUDY_MAPS_DIR"
"""The environment variable naming a folder of unpublished study maps, kept outside the
repository (docs/study-server.md, "Keeping maps secret")."""


def private_maps_dir() -> Path | None:
    value = os.environ.get(PRIVATE_MAPS_ENV, "").strip()
    return Path(value).expanduser() if value else None


@dataclass(frozen=True)
class StudyMaps:
    """The maps studies may name: the shipped ones (published with the code) and those of the
    private folder, with where each came from."""

    maps: dict[str, GridMap]
    private: frozenset[str]

    def source(self, name: str) -> str:
        return "private" if name in self.private else "shipped"


def study_maps(private: PathArg | None = None) -> StudyMaps:
    """The shipped maps plus the private folder's (``private``, by default ``STUDY_MAPS_DIR``).
    A private map may not reuse a shipped map's name: a name must pick one map."""
    shipped = load_maps(MAPS_DIR)
    folder = Path(private) if private is not None else private_maps_dir()
    if folder is None:
        return StudyMaps(shipped, frozenset())
    own = load_maps(folder)
    for name in own:
        if name in shipped:
            raise MapError(f"map name {name!r} is also a shipped map's; rename the private "
                           "map (names pick one map)", source=str(folder))
    return StudyMaps({**shipped, **own}, frozenset(own))


def save_map(grid: GridMap, path: PathArg) -> None:
    """Write ``grid`` in the canonical format. Writes a temporary file first and renames it,
    so a crash never leaves a half-written map behind."""
    p = Path(path)
    text = format_map_text(grid)
    tmp = p.with_name(p.name + ".tmp")
    try:
        tmp.write_text(text, encoding="utf-8", newline="\n")
        os.replace(tmp, p)
    except OSError as exc:
        with contextlib.suppress(OSError):  # the original error is the one worth reporting
            tmp.unlink(missing_ok=True)
        raise MapError(f"cannot write map file: {exc.strerror or exc}", source=str(p)) from None


def _natural_key(name: str) -> tuple[tuple[int, str], ...]:
    # re.split with a group alternates text and digit runs, so the parts line up by position
    parts = re.split(r"(\d+)", name)
    return tuple((int(part), "") if i % 2 else (0, part.lower()) for i, part in enumerate(parts))
