"""Reading study files: YAML text to a validated ``StudyConfig``, one file or a folder.

Checks that need the map library and the instruments run when those are given in the
validation context; the loaders always give them.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping
from pathlib import Path

from pydantic import ValidationError

from backend.domain.errors import MapError
from backend.map_library import study_maps
from backend.study.definitions.files import (
    PathArg,
    Problem,
    parse_yaml,
    raise_problems,
    read_text,
    validation_problems,
)
from backend.study.definitions.instruments import load_instruments
from backend.study.definitions.study import StudyConfig
from backend.study.errors import ConfigError

STUDY_CONFIG_DIR = Path(__file__).resolve().parents[3] / "study_config"
INSTRUMENTS_DIR = STUDY_CONFIG_DIR / "instruments"


def default_map_names() -> frozenset[str]:
    try:
        return frozenset(study_maps().maps)
    except MapError as exc:
        raise ConfigError(f"cannot load the map library: {exc}") from None


def parse_study(text: str, source: str, *, maps: Collection[str] | None = None,
                instruments: Collection[str] | None = None) -> StudyConfig:
    """Validate one study's YAML text. ``source`` names it in error messages. ``maps`` and
    ``instruments`` are the known names (dicts work); by default the map library (the shipped
    maps and the private folder, ``STUDY_MAPS_DIR``) and ``study_config/instruments``."""
    doc = parse_yaml(text, source)
    if doc.data is None:
        raise_problems(source, [Problem((), "the file is empty",
                                        "write the study's fields (see study_config/demo.yaml)")])
    map_names = default_map_names() if maps is None else frozenset(maps)
    if instruments is None:
        instruments = load_instruments(INSTRUMENTS_DIR)
    # the instruments themselves, when given, for the checks that look inside them
    definitions = dict(instruments) if isinstance(instruments, Mapping) else None
    try:
        return StudyConfig.model_validate(
            doc.data, context={"maps": map_names, "instruments": frozenset(instruments),
                               "instrument_definitions": definitions})
    except ValidationError as exc:
        raise_problems(source, validation_problems(exc, StudyConfig), doc.root)


def load_study(path: PathArg, *, maps: Collection[str] | None = None,
               instruments: Collection[str] | None = None) -> StudyConfig:
    """Read and validate one study file. Instruments come from ``instruments/`` next to the
    file, or from ``study_config/instruments`` when there is no such folder."""
    p = Path(path)
    if instruments is None:
        instruments = load_instruments(_instruments_dir(p.parent))
    return parse_study(read_text(p, "study"), str(p), maps=maps, instruments=instruments)


def load_studies(directory: PathArg = STUDY_CONFIG_DIR, *, maps: Collection[str] | None = None,
                 instruments: Collection[str] | None = None) -> dict[str, StudyConfig]:
    """Every ``*.yaml``/``*.yml`` study in ``directory`` (not its subfolders) keyed by slug.
    Problems in several files are reported together."""
    folder = Path(directory)
    if not folder.is_dir():
        raise ConfigError(f"{folder}: not a directory of study files. "
                          "Fix: create it or point to the folder holding <slug>.yaml files")
    map_names = default_map_names() if maps is None else frozenset(maps)
    if instruments is None:
        instruments = load_instruments(_instruments_dir(folder))
    studies: dict[str, StudyConfig] = {}
    origin: dict[str, Path] = {}
    errors: list[str] = []
    for path in sorted([*folder.glob("*.yaml"), *folder.glob("*.yml")]):
        try:
            study = load_study(path, maps=map_names, instruments=instruments)
        except ConfigError as exc:
            errors.append(exc.message)
            continue
        if study.slug in studies:
            errors.append(f"{path}: slug: {study.slug!r} is already used by {origin[study.slug]}. "
                          "Fix: give every study its own slug")
            continue
        studies[study.slug], origin[study.slug] = study, path
    if errors:
        raise ConfigError("\n".join(errors), detail={"problems": errors})
    return studies


def _instruments_dir(folder: Path) -> Path:
    local = folder / "instruments"
    return local if local.is_dir() else INSTRUMENTS_DIR
