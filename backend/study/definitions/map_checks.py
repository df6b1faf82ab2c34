"""Checks on a study's maps that need more than one field: generated maps that can be drawn
at all, and the warning for published maps in a study open to real participants."""

from __future__ import annotations

import random
from collections.abc import Iterable

from backend.domain.errors import DomainError
from backend.domain.fingerprint import VisibleKey, visible_key, visible_keys
from backend.domain.generator import generate_map
from backend.domain.grid import GridMap
from backend.map_library import MAPS_DIR, load_maps, study_maps
from backend.study.definitions.files import Problem
from backend.study.definitions.sections import MapsConfig


def generated_problems(maps: MapsConfig, main_rounds: int) -> list[Problem]:
    """Generated maps: the options must give maps at all (one is drawn with a fixed seed), and
    a per-study pool must have a map for every main round unless reuse is allowed."""
    generated = maps.generate
    if generated is None:
        return []
    problems = []
    try:
        generate_map(rng=random.Random(0), **generated.generator_options())
    except DomainError as exc:  # MapError included
        problems.append(Problem(("maps", "generate"), f"no map can be generated: {exc}",
                                "change the counts or densities"))
    size = generated.pool_size
    if generated.per == "study" and size is not None and size < main_rounds \
            and not maps.allow_reuse:
        problems.append(Problem(("maps", "generate", "pool_size"),
                                f"{main_rounds} main rounds need {main_rounds} different maps "
                                f"but pool_size is {size}",
                                "raise pool_size, or set maps.allow_reuse: true"))
    return problems


def published_keys(published: Iterable[GridMap]) -> set[VisibleKey]:
    """What a participant's board would match among the published maps (every symmetric
    image included)."""
    keys: set[VisibleKey] = set()
    for grid in published:
        keys |= visible_keys(grid)
    return keys


def public_map_warnings(slug: str, maps: MapsConfig, *, recruiting: bool,
                        library: dict[str, GridMap],
                        published: set[VisibleKey]) -> list[str]:
    """A warning when a study open to real participants plays main-round maps anyone can look
    up: maps shipped with the code, or private maps equal to one of them up to symmetry."""
    if not recruiting or maps.allow_public_maps or maps.generate is not None:
        return []
    public = [name for name in maps.pool
              if name in library and visible_key(library[name]) in published]
    if not public:
        return []
    return [f"study {slug!r} is open to real participants but its main rounds use published "
            f"maps ({', '.join(public)}): a participant can match the board against the "
            "public map files and read the slippery cells from them. Use maps.generate, or "
            "maps in a private folder (STUDY_MAPS_DIR); see docs/study-server.md, \"Keeping "
            "maps secret\". maps.allow_public_maps: true silences this (e.g. for a demo)."]


def published_map_warnings(slug: str, maps: MapsConfig, *, recruiting: bool) -> list[str]:
    """``public_map_warnings`` against the map library as it is on disk now (the shipped maps
    and the private folder)."""
    if not recruiting or maps.allow_public_maps or maps.generate is not None:
        return []  # nothing to look up: skip reading the map files
    return public_map_warnings(slug, maps, recruiting=recruiting, library=study_maps().maps,
                               published=published_keys(load_maps(MAPS_DIR).values()))
