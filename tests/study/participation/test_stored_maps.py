"""A round plays on the map stored with it; rounds stored before maps were kept fall back to
the library map of their name."""

from __future__ import annotations

from dataclasses import asdict

from backend.db.models import Round
from backend.domain.generator import generate_map_set
from backend.domain.mapfile import format_map_text
from backend.domain.rules import RoundParams
from backend.study.decisions.engine import grid_for
from backend.study.participation.game import board, game_for, initial_world


def test_a_round_plays_on_its_stored_map_not_on_the_library_map_of_its_name() -> None:
    (own,) = generate_map_set(1, seed="stored", name_prefix="SMALL1-")
    rules = asdict(RoundParams())
    # a stored map whose name happens to be a library map's: the stored text wins
    round_ = Round(id=1, kind="main", status="playing", last_seq=0, map_name="SMALL1",
                   map_text=format_map_text(own), rules=rules,
                   world=initial_world(own, rules))
    game = game_for(round_)
    assert game.grid.layout.holes == own.layout.holes
    assert game.grid.layout.holes != grid_for("SMALL1").layout.holes
    assert board(round_)["rows"] == 8


def test_a_round_stored_before_maps_were_kept_uses_the_library_map() -> None:
    rules = asdict(RoundParams(max_steps=50))
    library = grid_for("SMALL1")
    round_ = Round(id=2, kind="demo", status="playing", last_seq=0, map_name="SMALL1",
                   map_text=None, rules=rules, world=initial_world(library, rules))
    assert game_for(round_).grid == library
    assert board(round_)["rows"] == 4
