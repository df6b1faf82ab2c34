"""Which map a round is played on, resolved when the round starts and stored with it.

A written pool names maps of the library (the shipped maps and the private folder,
``STUDY_MAPS_DIR``). With ``maps.generate`` the main rounds' maps are drawn by the generator
from a seed that is an HMAC of the study's secret (``map_secrets``, made on first use) and the
map's name, and with maps per participant of their public id too. So the same participant's
round always gets the same map (a plan rebuilt at consent included), nobody without the
database can work the maps out, and the stored seed and the config snapshot regenerate the
stored map exactly (``regenerate``).
"""

from __future__ import annotations

import hashlib
import hmac
import random
import secrets
from dataclasses import dataclass

from sqlalchemy.orm import Session

from backend.db import repo
from backend.domain.generator import generate_map
from backend.domain.grid import GridMap
from backend.domain.mapfile import format_map_text
from backend.map_library import study_maps
from backend.study.definitions.sections import GeneratedMapsConfig
from backend.study.definitions.study import StudyConfig
from backend.study.errors import ConfigError

# exact as a double, so R (read.csv) and JavaScript read a seed without rounding it
SEED_BITS = 53


@dataclass(frozen=True)
class PlayedMap:
    name: str
    grid: GridMap
    source: str  # shipped | private | generated
    seed: int | None

    @property
    def text(self) -> str:
        return format_map_text(self.grid)


def map_seed(secret: str, message: str) -> int:
    digest = hmac.new(secret.encode(), message.encode(), hashlib.sha256).digest()
    return int.from_bytes(digest[:8], "big") >> (64 - SEED_BITS)


def seed_message(generated: GeneratedMapsConfig, map_name: str, public_id: str) -> str:
    if generated.per == "participant":
        return f"participant:{public_id}:{map_name}"
    return f"study:{map_name}"


def regenerate(generated: GeneratedMapsConfig, map_name: str, seed: int) -> GridMap:
    """The generated map of ``seed`` (what a round with that seed was played on)."""
    return generate_map(rng=random.Random(seed), name=map_name,
                        notes=f"Generated for a study round (seed {seed}).",
                        **generated.generator_options())


def round_map(session: Session, config: StudyConfig, *, public_id: str, map_name: str,
              round_kind: str) -> PlayedMap:
    generated = config.maps.generate
    if generated is not None and round_kind == "main":
        secret = repo.map_secret(session, config.slug, secrets.token_hex(32))
        seed = map_seed(secret, seed_message(generated, map_name, public_id))
        return PlayedMap(map_name, regenerate(generated, map_name, seed), "generated", seed)
    library = study_maps()
    grid = library.maps.get(map_name)
    if grid is None:  # the map file went away after the study was loaded
        raise ConfigError(f"study {config.slug!r}: map {map_name!r} is no longer in the map "
                          "library (shipped maps or STUDY_MAPS_DIR)")
    return PlayedMap(map_name, grid, library.source(map_name), None)
