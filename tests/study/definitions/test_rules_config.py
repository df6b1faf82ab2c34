"""The paper's intervention rules in study configs (``rules.cede_after_*``) and in what the
database stored: strict values, clear errors, and the flags reaching every Game a round uses."""

from __future__ import annotations

from dataclasses import asdict
from typing import Any

import pytest

from backend.db.models import Round
from backend.domain import Game, HumanAction, RobotAction, RoundParams, resolve_turn
from backend.domain.views import RobotView, robot_view
from backend.study.decisions import engine as decisions
from backend.study.decisions.engine import DecisionRequest, compute_decision, grid_for
from backend.study.definitions import STUDY_CONFIG_DIR, StudyConfig, load_studies, load_study
from backend.study.definitions.stored import LEGACY_RULES, config_from_snapshot, round_params
from backend.study.participation.game import game_for, initial_world, turn_view
from backend.study.participation.replay import _round_record
from tests.study.definitions.test_config import DEMO_TEXT, parse, the_problem, variant

FLAGS = ("cede_after_interruption", "cede_after_detection")
# what a round stored its rules as before the flags existed
OLD_RULES: dict[str, Any] = {"max_steps": 50, "alpha": 10.0, "rho": 2.0, "kappa": 30.0,
                             "detection_steps": 2, "interruption_steps": 1, "sensor_limit": 3}


def _set(**flags: Any) -> str:
    return variant(lambda d: d["rules"].update(flags))


# --- the config ------------------------------------------------------------------------------
def test_every_shipped_study_spells_out_the_papers_rules() -> None:
    for slug, study in load_studies().items():
        text = (STUDY_CONFIG_DIR / f"{slug}.yaml").read_text()
        assert all(f"  {flag}: true" in text for flag in FLAGS), slug
        params = study.round_params()
        assert params.cede_after_interruption and params.cede_after_detection


def test_the_defaults_are_the_papers_and_spelling_them_out_changes_nothing() -> None:
    shipped = parse(DEMO_TEXT)
    unspelled = parse(variant(lambda d: [d["rules"].pop(flag) for flag in FLAGS]))
    assert unspelled.rules.cede_after_interruption and unspelled.rules.cede_after_detection
    assert unspelled.content_hash == shipped.content_hash


@pytest.mark.parametrize(("interruption", "detection"), [(False, False), (True, False),
                                                          (False, True)])
def test_the_flags_reach_the_rounds_params(interruption: bool, detection: bool) -> None:
    config = parse(_set(cede_after_interruption=interruption, cede_after_detection=detection))
    assert config.round_params() == RoundParams(max_steps=50, sensor_limit=3,
                                                cede_after_interruption=interruption,
                                                cede_after_detection=detection)
    assert config.content_hash != parse(DEMO_TEXT).content_hash  # a different study
    # what flow.start_round stores, read back as the trial service and the replay read it
    rules = asdict(config.round_params())
    round_ = Round(map_name="SMALL1", rules=rules, world=initial_world(grid_for("SMALL1"), rules))
    assert game_for(round_).params == config.round_params()


@pytest.mark.parametrize("flag", FLAGS)
@pytest.mark.parametrize(("value", "shown"), [("yes", "'yes'"), ("false", "'false'"),
                                              (1, "1"), (0, "0"), (None, "None"),
                                              ([True], "[True]")])
def test_a_flag_that_is_not_true_or_false_is_refused(flag: str, value: Any,
                                                     shown: str) -> None:
    line = the_problem(_set(**{flag: value}), f"rules.{flag}")
    assert f"expected true or false, got {shown}" in line
    assert "Fix: write true or false (true = the paper's rule" in line


def test_an_unknown_rule_suggests_the_flag() -> None:
    line = the_problem(_set(cede_after_interuption=False), "rules.cede_after_interuption")
    assert "did you mean 'cede_after_interruption'" in line


# --- what the database stored ----------------------------------------------------------------
def test_a_round_stored_before_the_flags_replays_without_them() -> None:
    assert round_params(OLD_RULES) == RoundParams(**OLD_RULES, **LEGACY_RULES)
    assert not any(LEGACY_RULES.values())
    round_ = Round(map_name="SMALL1", rules=OLD_RULES,
                   world=initial_world(grid_for("SMALL1"), OLD_RULES))
    game = game_for(round_)
    assert not game.params.cede_after_interruption and not game.params.cede_after_detection
    # its log may hold two interruptions in a row: they replay as logged
    state = game.initial_state()
    move = game.legal_human_actions(state)[0]
    for _ in range(2):
        out = resolve_turn(game, state, int(move), int(RobotAction.INTERRUPT))
        assert out.effective_robot_action is RobotAction.INTERRUPT
        state = out.after
    # the admin replay shows the rules it applied
    assert _round_record(round_)["rules"] == asdict(RoundParams(**OLD_RULES, **LEGACY_RULES))
    # and a round that names its rules keeps them
    current = asdict(RoundParams(max_steps=50))
    assert round_params(current) == RoundParams(max_steps=50)


def test_a_study_version_stored_before_the_flags_keeps_its_rules() -> None:
    shipped = load_study(STUDY_CONFIG_DIR / "data_collection.yaml")
    snapshot = shipped.model_dump(mode="json")
    assert config_from_snapshot(snapshot) == shipped  # a current snapshot is read as it is
    old = {**snapshot, "rules": {k: v for k, v in snapshot["rules"].items()
                                 if k not in LEGACY_RULES}}  # the later rules are all missing
    rebuilt = config_from_snapshot(old)
    assert isinstance(rebuilt, StudyConfig)
    assert not rebuilt.rules.cede_after_interruption and not rebuilt.rules.cede_after_detection
    assert rebuilt.round_params() == RoundParams(**LEGACY_RULES)  # otherwise the paper's


def test_a_decision_sees_the_rounds_rules(monkeypatch: pytest.MonkeyPatch) -> None:
    seen: list[RobotView] = []
    def spy(game: Game, state: Any, action: HumanAction) -> RobotView:
        seen.append(robot_view(game, state, action))
        return seen[-1]

    monkeypatch.setattr(decisions, "robot_view", spy)
    grid = grid_for("SMALL1")
    for rules, can in ((asdict(RoundParams(max_steps=50)), False), (OLD_RULES, True)):
        game = Game(grid, round_params(rules))
        state = game.initial_state()
        move = game.legal_human_actions(state)[0]
        state = resolve_turn(game, state, int(move), int(RobotAction.INTERRUPT)).after
        request = DecisionRequest(settings={"policy": "heuristic", "style": "interrupt"},
                                  map_name="SMALL1", rules=rules, world=tuple(state),
                                  human_action=int(move), policy_state={}, seed=1)
        compute_decision(request)
        decisions.fallback_decision(request, "test", 0.0, policy="heuristic")
        assert [v.can_intervene for v in seen[-2:]] == [can, can]


def test_an_overridden_intervention_reads_as_a_normal_move_to_the_participant() -> None:
    game = Game(grid_for("SMALL1"), RoundParams(max_steps=50))
    state = game.initial_state()
    move = game.legal_human_actions(state)[0]
    state = resolve_turn(game, state, int(move), int(RobotAction.INTERRUPT)).after
    turn = turn_view(resolve_turn(game, state, int(move),
                                  int(RobotAction.INTERRUPT_EXPLAIN)))
    assert turn["robot_action"] == "no_assist" and turn["intervened"] is False
    assert turn["message"] == f"You moved {move.direction.label}."
    assert turn["explanation"] is None and turn["step_cost"] == 1
    assert turn["pos_after"] != turn["pos_before"] or turn["fell"]


# --- the robot's way where it believes the goal cut off --------------------------------------
def test_the_cut_off_route_is_on_in_every_shipped_study_and_off_for_stored_rounds() -> None:
    for study in load_studies().values():
        assert study.round_params().cut_off_crosses_fewest
    assert LEGACY_RULES["cut_off_crosses_fewest"] is False
    assert not round_params(OLD_RULES).cut_off_crosses_fewest
    assert round_params(asdict(RoundParams())).cut_off_crosses_fewest
    line = the_problem(_set(cut_off_crosses_fewest="yes"), "rules.cut_off_crosses_fewest")
    assert "expected true or false, got 'yes'" in line
