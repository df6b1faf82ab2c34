"""The ``maps:`` block: a written pool or generated maps, and the checks on each."""

from __future__ import annotations

from typing import Any

import pytest
import yaml

from backend.study.definitions import STUDY_CONFIG_DIR, parse_study
from backend.study.errors import ConfigError


def evaluation_with(maps: dict[str, Any]) -> str:
    config = yaml.safe_load((STUDY_CONFIG_DIR / "evaluation.yaml").read_text())
    config["maps"] = maps
    return yaml.safe_dump(config, sort_keys=False)


def test_the_shipped_studies_generate_their_main_maps_per_participant() -> None:
    study = parse_study((STUDY_CONFIG_DIR / "evaluation.yaml").read_text(), "evaluation.yaml")
    assert study.maps.generate is not None and study.maps.generate.per == "participant"
    assert study.maps.generate.generator_options()["hole_density"] == 0.15


@pytest.mark.parametrize(("maps", "fragment"), [
    ({}, "no maps for the main rounds"),
    ({"pool": ["MAP4"], "generate": {"per": "study"}}, "both maps.pool and maps.generate"),
    ({"generate": {"per": "participant", "pool_size": 6}}, "pool_size is for per: study"),
    ({"generate": {"per": "study", "pool_size": 2}}, "pool_size is 2"),
    ({"generate": {"hole_density": 0.5, "slippery_density": 0.5}}, "no map can be generated"),
    ({"generate": {"per": "everyone"}}, "maps.generate.per"),
    ({"generate": {"n_rows": 40}}, "maps.generate.n_rows"),
    ({"generate": {"hole_densty": 0.1}}, "hole_densty"),
    ({"pool": ["MAP4", "MAP5", "MAP7", "MAP8", "MAP10", "MAP12"],
      "allow_public_maps": "yes"}, "allow_public_maps"),
])
def test_bad_maps_blocks_are_refused_with_the_fix(maps: dict[str, Any], fragment: str) -> None:
    with pytest.raises(ConfigError, match=fragment.replace(".", r"\.")):
        parse_study(evaluation_with(maps), "evaluation.yaml")


def test_a_generated_per_study_pool_may_be_short_with_reuse() -> None:
    study = parse_study(evaluation_with({"generate": {"per": "study", "pool_size": 2},
                                         "allow_reuse": True}), "evaluation.yaml")
    assert study.maps.generated_names(study.main_round_count) == ("gen-1", "gen-2")
