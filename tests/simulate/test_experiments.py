"""Experiment definitions: the paper's populations, episode enumeration and agent-free seeds."""

from __future__ import annotations

from collections import defaultdict

import pytest

from backend.humans import DynamicHuman, StaticHuman
from backend.simulate import experiments as ex


def test_populations_follow_the_paper() -> None:
    expertise = [ex.human_factory(u) for u in ex.POPULATIONS["expertise"]]
    assert [f.psi for f in expertise] == [0.8, 0.6, 0.4, 0.2]  # psi = 1 - epsilon, exactly
    assert {str(f.compliance) for f in expertise} == {"beta(75,25)"}
    compliance = [ex.human_factory(u) for u in ex.POPULATIONS["compliance"]]
    assert {f.psi for f in compliance} == {0.5}
    assert [str(f.compliance) for f in compliance] == [
        "beta(20,80)", "beta(40,60)", "beta(60,40)", "beta(80,20)"]
    dynamic = [ex.human_factory(u) for u in ex.POPULATIONS["dynamic"]]
    assert [f.rules.name for f in dynamic if f.rules] == [
        "dislikes_take_control", "likes_explanations", "outcome_driven"]
    assert all(isinstance(f.build(), DynamicHuman) and f.psi == 0.7 for f in dynamic)
    assert all(isinstance(f.build(), StaticHuman) for f in expertise + compliance)


def test_every_agent_builds() -> None:
    grid = ex.all_maps()["SMALL1"]
    for agent in ex.AGENTS:
        for knowledge in ex.WORLD_MODELS:
            assert ex.build_policy(agent, grid, 10, knowledge) is not None
    with pytest.raises(ValueError, match="valid agents"):
        ex.build_policy("nope", grid, 10, "belief")


def test_specs_cover_every_combination_once() -> None:
    specs = ex.episode_specs(["bayes_pomcp", "heuristic_interrupt", "bayes_pomcp"],
                             ["MAP4", "MAP5"], [0, 2, 2], list(ex.POPULATIONS),
                             n_sims=10, max_steps=20, world_model="belief")
    assert len(specs) == 2 * 2 * 2 * 11
    assert len({s.key() for s in specs}) == len(specs)


def test_episode_seed_depends_on_the_episode_not_the_agent() -> None:
    specs = ex.episode_specs(ex.AGENTS, ["MAP4", "MAP7"], [0, 1], list(ex.POPULATIONS),
                             n_sims=10, max_steps=20, world_model="belief")
    by_episode: dict[tuple[object, ...], set[int]] = defaultdict(set)
    for s in specs:
        by_episode[s.seed, s.map_name, s.population, s.user].add(s.episode_seed)
    assert all(len(seeds) == 1 for seeds in by_episode.values())
    distinct = {next(iter(seeds)) for seeds in by_episode.values()}
    assert len(distinct) == len(by_episode)  # and every episode gets its own stream
    # stable across processes and releases (crc32, not hash()): pin one value
    user = ex.POPULATIONS["expertise"][0]
    assert ex.episode_seed(0, "MAP4", "expertise", user) == 3561696871


def test_non_planner_keys_ignore_planner_settings() -> None:
    user = ex.POPULATIONS["expertise"][0]
    a = ex.EpisodeSpec("heuristic_interrupt", "MAP4", 0, "expertise", user, 10, 20, "belief")
    b = ex.EpisodeSpec("heuristic_interrupt", "MAP4", 0, "expertise", user, 500, 20, "true_map")
    assert a.key() == b.key()
    c = ex.EpisodeSpec("pomcp", "MAP4", 0, "expertise", user, 10, 20, "belief")
    d = ex.EpisodeSpec("pomcp", "MAP4", 0, "expertise", user, 500, 20, "belief")
    assert c.key() != d.key()


def test_an_episode_replays_exactly_from_its_spec() -> None:
    user = ex.POPULATIONS["dynamic"][1]
    spec = ex.EpisodeSpec("bayes_pomcp", "SMALL1", 3, "dynamic", user, 10, 20, "belief")
    timing = {"mean_decision_ms", "median_decision_ms", "max_decision_ms"}
    first, second = ex.play_episode(spec), ex.play_episode(spec)
    assert tuple(first) == ex.COLUMNS
    assert {k: v for k, v in first.items() if k not in timing} == {
        k: v for k, v in second.items() if k not in timing}
    assert first["dynamic_rule"] == "likes_explanations"
    assert (first["theta_a"], first["theta_b"], first["psi"]) == ("50", "50", "0.7")
