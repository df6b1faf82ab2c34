"""Study configuration: shipped studies, content hash, errors that name file, field and fix."""

from __future__ import annotations

import copy
import hashlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import yaml

from backend.domain.rules import RoundParams
from backend.map_library import load_maps
from backend.study.definitions import (
    INSTRUMENTS_DIR,
    STUDY_CONFIG_DIR,
    ConditionConfig,
    StudyConfig,
    load_studies,
    load_study,
    parse_study,
)
from backend.study.definitions.instruments import load_instruments
from backend.study.errors import ConfigError, NotFound

MAPS = load_maps()
INSTRUMENTS = load_instruments(INSTRUMENTS_DIR)
DEMO_TEXT = (STUDY_CONFIG_DIR / "demo.yaml").read_text()
DEMO: dict[str, Any] = yaml.safe_load(DEMO_TEXT)


def parse(text: str, source: str = "demo.yaml") -> StudyConfig:
    return parse_study(text, source, maps=MAPS, instruments=INSTRUMENTS)


def variant(change: Callable[[dict[str, Any]], object]) -> str:
    data = copy.deepcopy(DEMO)
    change(data)
    return yaml.safe_dump(data, sort_keys=False)


def problems_of(text: str) -> list[str]:
    with pytest.raises(ConfigError) as info:
        parse(text)
    assert info.value.code == "config_error"
    lines = info.value.message.splitlines()
    assert lines == info.value.detail["problems"]
    return lines


def the_problem(text: str, field: str) -> str:
    """The one problem reported for ``field``; checks it has the file, field, fix shape."""
    matches = [line for line in problems_of(text) if line.startswith(f"demo.yaml: {field}: ")]
    assert len(matches) == 1, problems_of(text)
    assert ". Fix: " in matches[0]
    return matches[0]


# --- the shipped studies ---------------------------------------------------------------------
@pytest.fixture(scope="module")
def studies() -> dict[str, StudyConfig]:
    return load_studies()


def test_the_three_shipped_studies_load(studies: dict[str, StudyConfig]) -> None:
    assert set(studies) == {"demo", "data_collection", "evaluation"}
    assert all(s.content_hash == load_study(STUDY_CONFIG_DIR / f"{slug}.yaml").content_hash
               for slug, s in studies.items())


def test_demo_study(studies: dict[str, StudyConfig]) -> None:
    demo = studies["demo"]
    assert demo.open and demo.max_participants is None
    assert demo.main_round_count == 2 and demo.rounds_per_condition == 1
    assert [c.policy for c in demo.conditions] == ["heuristic", "bayes_pomcp"]
    assert demo.condition("bayes_pomcp").planner is not None
    assert demo.condition("bayes_pomcp").planner.n_sims == 100  # type: ignore[union-attr]
    assert demo.round_params() == RoundParams(max_steps=50, sensor_limit=3)
    assert demo.demo is not None and len(demo.practice) == 1
    used = {*demo.maps.pool, demo.demo.map, *(p.map for p in demo.practice)}
    assert all(MAPS[m].layout.n_rows == MAPS[m].layout.n_cols == 4 for m in used)
    assert demo.questionnaires.pre_study == ("demographics",)
    assert demo.questionnaires.post_round == ("trust",)
    assert demo.questionnaires.post_study_ranking


def test_data_collection_study_is_the_papers_1x5_design(studies: dict[str, StudyConfig]) -> None:
    study = studies["data_collection"]
    assert study.condition_ids == ("no_assist", "interrupt", "take_control",
                                   "interrupt_explain", "take_control_explain")
    for c in study.conditions:
        assert c.policy == ("no_assist" if c.id == "no_assist" else "heuristic")
        assert c.style == (None if c.id == "no_assist" else c.id)
    # the paper's ten published main maps can be looked up, so every participant plays ten
    # generated 8x8 maps of their own (issue 19)
    assert study.main_round_count == 10 and study.maps.pool == ()
    assert study.maps.generate is not None and study.maps.generate.per == "participant"
    assert (study.maps.generate.n_rows, study.maps.generate.n_cols) == (8, 8)
    assert all(MAPS[w.map].layout.n_rows == 8 for w in (study.demo, *study.practice) if w)
    assert study.demo is not None and len(study.practice) == 3
    assert study.rules.sensor_limit is None and study.counterbalance == "latin_square"
    assert len({c.label for c in study.conditions}) == 5


def test_evaluation_study_gives_every_policy_the_same_decision_time(
        studies: dict[str, StudyConfig]) -> None:
    study = studies["evaluation"]
    assert [c.policy for c in study.conditions] == ["heuristic", "bayes_pomcp",
                                                    "adv_bayes_pomcp"]
    assert study.condition("heuristic").style in ("interrupt_explain", "take_control_explain")
    assert study.main_round_count == 6
    assert study.maps.generate is not None and study.maps.generate.per == "participant"
    assert study.rules.sensor_limit == 5
    times = {c.min_decision_time_s for c in study.conditions}
    assert len(times) == 1 and None not in times
    (answer_s,) = times
    for c in study.conditions:
        if c.uses_planner:
            # the budget where quality peaks (issue 15), and a guard that ends any search
            # before the common answer time, which every robot then waits for without CPU
            assert c.planner is not None and c.planner.max_time_s is not None
            assert c.planner.n_sims == 100
            assert c.planner.max_time_s < answer_s
    assert study.questionnaires.pre_study == ("demographics", "nars")
    assert study.questionnaires.post_round == ("trust", "likeability", "willingness")


def test_shipped_warmup_maps_are_not_main_round_maps(studies: dict[str, StudyConfig]) -> None:
    for study in studies.values():
        warmups = [*([study.demo] if study.demo else []), *study.practice]
        assert not {w.map for w in warmups} & set(study.maps.pool)


# --- content hash ----------------------------------------------------------------------------
def test_content_hash_is_the_sha256_of_the_canonical_json() -> None:
    config = parse(DEMO_TEXT)
    assert config.content_hash == hashlib.sha256(config.canonical_json().encode()).hexdigest()
    assert len(config.content_hash) == 64
    assert parse(DEMO_TEXT).content_hash == config.content_hash


def test_content_hash_ignores_formatting_comments_and_spelled_out_defaults() -> None:
    config = parse(DEMO_TEXT)
    reformatted = yaml.safe_dump(DEMO, sort_keys=True)  # no comments, other key order
    assert parse(reformatted).content_hash == config.content_hash
    with_defaults = variant(lambda d: d["rules"].update(detection_steps=2, interruption_steps=1))
    assert parse(with_defaults).content_hash == config.content_hash


def test_content_hash_survives_a_round_trip_through_json() -> None:
    config = parse(DEMO_TEXT)
    again = StudyConfig.model_validate(config.model_dump(mode="json"))
    assert again == config and again.content_hash == config.content_hash


@pytest.mark.parametrize("change", [
    lambda d: d.update(title="Another title"),
    lambda d: d["rules"].update(max_steps=51),
    lambda d: d["conditions"][1]["planner"].update(n_sims=101),
    lambda d: d["maps"].update(pool=["SMALL4", "SMALL3"]),
    lambda d: [c.update(min_decision_time_s=1.0) for c in d["conditions"]],
])
def test_content_hash_changes_when_a_field_changes(change: Callable[[dict[str, Any]], None]
                                                   ) -> None:
    assert parse(variant(change)).content_hash != parse(DEMO_TEXT).content_hash


# --- errors: file, field and fix -------------------------------------------------------------
def test_unknown_field_suggests_the_right_one() -> None:
    line = the_problem(DEMO_TEXT.replace("pilot: false", "pilott: false"), "pilott")
    assert "unknown field" in line and "did you mean 'pilot'" in line


def test_unknown_nested_field() -> None:
    text = variant(lambda d: d["conditions"][1]["planner"].update(n_simz=5))
    line = the_problem(text, "conditions.1.planner.n_simz")
    assert "allowed here: explain, max_time_s, n_sims, robot_knowledge, world_model" in line


@pytest.mark.parametrize(("field", "value", "fragment"), [
    ("estimated_minutes", "ten", "expected a whole number, got 'ten'"),
    ("open", [1], "expected true or false"),
    ("title", 12, "expected text, got 12"),
    ("conditions", "all", "expected a list"),
])
def test_wrong_types(field: str, value: Any, fragment: str) -> None:
    assert fragment in the_problem(variant(lambda d: d.update({field: value})), field)


def test_wrong_type_in_a_nested_field_and_out_of_range() -> None:
    text = variant(lambda d: d["rules"].update(max_steps="many", sensor_limit=-1))
    assert "whole number" in the_problem(text, "rules.max_steps")
    assert "at least 0" in the_problem(text, "rules.sensor_limit")


def test_unknown_literal_lists_the_choices() -> None:
    line = the_problem(variant(lambda d: d.update(counterbalance="latin")), "counterbalance")
    assert "'latin_square', 'full_permutation' or 'random'" in line


def test_duplicate_condition_ids() -> None:
    text = variant(lambda d: d["conditions"][1].update(id="interrupt_explain"))
    line = the_problem(text, "conditions.1.id")
    assert "already used by conditions.0" in line and "its own id" in line


def test_unknown_map_in_pool_and_demo() -> None:
    text = variant(lambda d: (d["maps"].update(pool=["SMALL3", "SMAL4"]),
                              d["demo"].update(map="NOWHERE")))
    assert "did you mean 'SMALL4'" in the_problem(text, "maps.pool.1")
    assert "use a map of the library" in the_problem(text, "demo.map")


def test_too_few_maps_unless_reuse_is_allowed() -> None:
    text = variant(lambda d: d["maps"].update(pool=["SMALL3"]))
    line = the_problem(text, "maps.pool")
    assert "need 2 different maps but the pool has 1" in line and "allow_reuse" in line
    reuse = variant(lambda d: d["maps"].update(pool=["SMALL3"], allow_reuse=True))
    assert parse(reuse).maps.allow_reuse


def test_unknown_instrument() -> None:
    text = variant(lambda d: d["questionnaires"].update(post_round=["trsut"]))
    line = the_problem(text, "questionnaires.post_round.0")
    assert "unknown instrument 'trsut' (did you mean 'trust'?)" in line


@pytest.mark.parametrize(("url", "fragment"), [
    ("https://x.org/done?cc={code}", "placeholder {code} is not supported"),
    ("https://x.org/done?cc={}", "placeholder {} is not supported"),
    ("https://x.org/done?cc={completion_code!r}", "placeholder {completion_code}"),
    ("https://x.org/done?cc={completion_code", "unbalanced braces"),
    ("x.org/done?cc={completion_code}", "is not a web address"),
])
def test_bad_redirect_url(url: str, fragment: str) -> None:
    text = variant(lambda d: d["completion"].update(redirect_url=url))
    assert fragment in the_problem(text, "completion.redirect_url")


def test_redirect_url_with_both_placeholders_is_filled_and_quoted() -> None:
    url = "https://x.org/done?cc={completion_code}&p={participant_code}&lit={{x}}"
    config = parse(variant(lambda d: d["completion"].update(redirect_url=url)))
    assert config.completion.redirect_for("a b/c") == \
        "https://x.org/done?cc=DEMO2024&p=a%20b%2Fc&lit={x}"
    assert parse(DEMO_TEXT).completion.redirect_for("p1") is None


@pytest.mark.parametrize(("change", "field", "fragment"), [
    (lambda d: d["conditions"][0].pop("style"), "conditions.0.style",
     "a heuristic condition needs a style"),
    (lambda d: d["conditions"][0].update(style="no_assist"), "conditions.0.style",
     "not an intervention style"),
    (lambda d: d["conditions"][1].update(style="interrupt"), "conditions.1.style",
     "bayes_pomcp takes no style"),
    (lambda d: d["conditions"][0].update(planner={"n_sims": 5}), "conditions.0.planner",
     "heuristic takes no planner block"),
    (lambda d: d["conditions"][0].update(policy="no_assist"), "conditions.0.style",
     "no_assist takes no style"),
])
def test_policy_style_and_planner_rules(change: Callable[[dict[str, Any]], None], field: str,
                                        fragment: str) -> None:
    assert fragment in the_problem(variant(change), field)


def test_planner_policies_get_default_planner_settings() -> None:
    config = parse(variant(lambda d: d["conditions"][1].pop("planner")))
    planner = config.condition("bayes_pomcp").planner
    assert planner is not None and (planner.n_sims, planner.max_time_s) == (100, 0.5)


@pytest.mark.parametrize(("change", "field", "fragment"), [
    (lambda d: d["demo"].update(condition="interupt_explain"), "demo.condition",
     "no declared condition 'interupt_explain' (did you mean 'interrupt_explain'?)"),
    (lambda d: d["practice"][0]["condition"].update(id="bayes_pomcp"),
     "practice.0.condition.id", "also a declared condition's id"),
    (lambda d: d["practice"].append({"map": "SMALL2", "condition": {
        "id": "demo_robot", "label": "X", "policy": "no_assist"}}),
     "practice.1.condition.id", "differs from the one at demo.condition"),
    (lambda d: d["practice"][0].update(map="SMALL3"), "practice.0.map",
     "is also in maps.pool"),
    (lambda d: d["recruitment"].update(participant_id_param="PID"),
     "recruitment.participant_id_param", "not in recruitment.params"),
    (lambda d: d.update(conditions=d["conditions"][:1]), "questionnaires.post_study_ranking",
     "needs at least two conditions"),
    (lambda d: d["conditions"][1].update(label="Robot A"), "conditions.1.label",
     "already used by conditions.0"),
    (lambda d: d["completion"].pop("code"), "completion.code", "required field is missing"),
])
def test_cross_field_rules(change: Callable[[dict[str, Any]], None], field: str,
                           fragment: str) -> None:
    assert fragment in the_problem(variant(change), field)


def test_every_problem_is_listed_with_its_line() -> None:
    text = DEMO_TEXT.replace("pool: [SMALL3, SMALL4]", "pool: [SMALL3, SMAL4]").replace(
        "post_round: [trust]", "post_round: [trsut]")
    lines = problems_of(text)
    # the map, the instrument, and the attention check placed in the trust questionnaire
    assert len(lines) == 3
    assert sum("attention_checks.items.1.round" in line for line in lines) == 1
    pool_line = DEMO_TEXT.splitlines().index("  pool: [SMALL3, SMALL4]") + 1
    assert f"(line {pool_line}). Fix:" in the_problem(text, "maps.pool.1")


def test_yaml_syntax_error_names_file_and_line() -> None:
    text = DEMO_TEXT.replace("  max_steps: 50", "  max_steps: [50")
    bad_line = DEMO_TEXT.splitlines().index(next(
        line for line in DEMO_TEXT.splitlines() if line.startswith("  max_steps: 50"))) + 1
    (line,) = problems_of(text)
    assert line.startswith("demo.yaml: line ")
    reported = int(line.split("line ", 1)[1].split(",", 1)[0])
    assert bad_line <= reported <= bad_line + 1  # PyYAML notices at the next token
    assert "YAML syntax error" in line and "Fix: " in line


def test_duplicate_yaml_keys_are_refused() -> None:
    (line,) = problems_of(DEMO_TEXT.replace("pilot: false", "pilot: false\nopen: false"))
    assert "duplicate key 'open'" in line and "line " in line


def test_empty_file_and_wrong_top_level() -> None:
    assert "the file is empty" in problems_of("")[0]
    assert "expected a mapping" in problems_of("- just\n- a list\n")[0]


# --- helpers ---------------------------------------------------------------------------------
def test_helpers() -> None:
    config = parse(DEMO_TEXT)
    assert config.condition("interrupt_explain").label == "Robot A"
    assert config.condition("demo_robot").policy == "heuristic"  # inline conditions too
    with pytest.raises(NotFound):
        config.condition("nope")
    assert config.demo is not None and config.demo.condition_id == "demo_robot"
    assert config.practice[0].condition_id == "practice_robot"
    assert isinstance(config.resolve_condition(config.demo.condition), ConditionConfig)
    assert config.resolve_condition("bayes_pomcp").policy == "bayes_pomcp"
    assert config.instrument_ids == ("demographics", "trust", "frozen_lake_comprehension")
    assert config.condition("interrupt_explain").robot_action is not None
    assert config.condition("bayes_pomcp").robot_action is None


# --- folders ---------------------------------------------------------------------------------
def test_load_studies_refuses_two_files_with_one_slug(tmp_path: Path) -> None:
    (tmp_path / "a.yaml").write_text(DEMO_TEXT)
    (tmp_path / "b.yaml").write_text(DEMO_TEXT)
    with pytest.raises(ConfigError) as info:
        load_studies(tmp_path, maps=MAPS, instruments=INSTRUMENTS)
    assert "b.yaml: slug: 'demo' is already used by" in info.value.message
    assert "a.yaml" in info.value.message


def test_load_studies_reports_problems_of_every_file(tmp_path: Path) -> None:
    (tmp_path / "a.yaml").write_text(DEMO_TEXT.replace("pilot: false", "pilott: false"))
    (tmp_path / "b.yaml").write_text(DEMO_TEXT.replace("slug: demo", "slug: Bad Slug"))
    with pytest.raises(ConfigError) as info:
        load_studies(tmp_path, maps=MAPS, instruments=INSTRUMENTS)
    assert "a.yaml: pilott: unknown field" in info.value.message
    assert "b.yaml: slug: 'Bad Slug' has characters" in info.value.message


def test_a_study_folder_without_instruments_uses_the_shipped_ones(tmp_path: Path) -> None:
    (tmp_path / "demo.yaml").write_text(DEMO_TEXT)
    assert set(load_studies(tmp_path)) == {"demo"}


def test_missing_study_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="no such study file"):
        load_study(tmp_path / "missing.yaml")


def test_world_model_and_its_old_name() -> None:
    from backend.study.decisions.engine import world_model

    text = variant(lambda d: d["conditions"][1]["planner"].update(world_model="walls"))
    line = the_problem(text, "conditions.1.planner.world_model")
    assert "belief" in line and "robot_map" in line
    both = variant(lambda d: d["conditions"][1]["planner"].update(world_model="belief",
                                                                  robot_knowledge="robot"))
    assert "give world_model only" in the_problem(both, "conditions.1.planner")
    # configs stored before the rename still build the robot they described
    assert world_model({"robot_knowledge": "robot"}) == "robot_map"
    assert world_model({"robot_knowledge": "true_map"}) == "true_map"
    assert world_model({}) == "belief"
