"""The simulate CLI end to end on tiny settings: run, resume, append, errors, summary, plot,
compute."""

from __future__ import annotations

import csv
import statistics
from collections import defaultdict
from pathlib import Path

import pytest

from backend.simulate import experiments as ex
from backend.simulate import report
from backend.simulate.__main__ import main

TINY = ["--maps", "SMALL1", "--seeds", "0", "--sims", "10", "--max-steps", "20"]
USERS = sum(len(users) for users in ex.POPULATIONS.values())  # 11


def rows_of(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def keys_of(path: Path) -> list[tuple[str, ...]]:
    return [tuple(r[c] for c in ex.KEY_COLUMNS) for r in rows_of(path)]


@pytest.fixture(scope="module")
def results(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("sim") / "simulations.csv"
    assert main(["run", "--out", str(out), "--workers", "2", *TINY]) == 0
    return out


def test_run_writes_one_row_per_episode(results: Path) -> None:
    rows = rows_of(results)
    assert len(rows) == len(ex.DEFAULT_AGENTS) * USERS
    assert tuple(rows[0]) == ex.COLUMNS
    assert {r["agent"] for r in rows} == set(ex.DEFAULT_AGENTS)
    assert len(set(keys_of(results))) == len(rows)
    for r in rows:
        planner = ex.is_planner(r["agent"])
        assert (r["n_sims"], r["world_model"]) == (("10", "belief") if planner else ("", ""))
        assert int(r["decisions"]) >= 1 and float(r["mean_decision_ms"]) >= 0
        assert r["compliance_rate"] == "" or 0 <= float(r["compliance_rate"]) <= 1


def test_rerun_skips_everything_and_more_seeds_append(results: Path, tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str]
                                                      ) -> None:
    out = tmp_path / "copy.csv"
    out.write_bytes(results.read_bytes())
    before = out.read_bytes()
    assert main(["run", "--out", str(out), "--workers", "1", *TINY]) == 0
    assert out.read_bytes() == before
    assert "0 episode(s) written" in capsys.readouterr().err
    args = ["run", "--out", str(out), "--workers", "2", "--agents", "heuristic_interrupt",
            "no_assist", "--maps", "SMALL1", "--seeds", "0", "1", "--max-steps", "20"]
    assert main(args) == 0
    keys = keys_of(out)
    assert len(keys) == len(set(keys))
    new = keys[len(rows_of(results)):]
    # heuristic_interrupt seed 0 was already there: only seed 1 of it, both seeds of no_assist
    assert len(new) == 3 * USERS
    assert sum(1 for k in new if k[0] == "heuristic_interrupt") == USERS


def test_an_incomplete_last_line_is_dropped_and_rerun(results: Path, tmp_path: Path) -> None:
    out = tmp_path / "cut.csv"
    data = results.read_bytes()
    out.write_bytes(data[: data.rfind(b"\n", 0, len(data) - 1) + 10])  # cut the last row
    assert main(["run", "--out", str(out), "--workers", "1", *TINY]) == 0
    assert sorted(keys_of(out)) == sorted(keys_of(results))


@pytest.mark.parametrize(("args", "message"), [
    (["--agents", "bayes_pomcp", "robot9"], "unknown agent 'robot9'; valid agents: bayes_pomcp"),
    (["--maps", "MAP99"], "unknown map 'MAP99'; valid maps: SMALL1"),
    (["--populations", "experts"], "valid populations: expertise, compliance, dynamic"),
    (["--sims", "0"], "must be at least 1"),
    (["--workers", "two"], "expected a whole number"),
    (["--world-model", "oracle"], "invalid choice: 'oracle'"),
    (["--seeds", "x"], "invalid int value"),
])
def test_bad_arguments_exit_2_with_a_clear_message(
        args: list[str], message: str, tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["run", "--out", str(tmp_path / "x.csv"), *args])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "x.csv").exists()


def test_foreign_or_missing_csv_is_an_error(tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    other = tmp_path / "other.csv"
    other.write_text("a,b\n1,2\n")
    assert main(["run", "--out", str(other), *TINY]) == 2
    assert "other columns" in capsys.readouterr().err
    assert main(["summary", "--csv", str(tmp_path / "none.csv")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_summary_matches_a_hand_computation(results: Path, tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    md = tmp_path / "out" / "summary.md"
    assert main(["summary", "--csv", str(results), "--markdown", str(md)]) == 0
    printed = capsys.readouterr().out
    scores: dict[tuple[str, str], list[float]] = defaultdict(list)
    for r in rows_of(results):
        scores[r["agent"], r["population"]].append(float(r["score"]))
        scores[r["agent"], "overall"].append(float(r["score"]))
    cells = report.summarise(rows_of(results)).cells
    assert set(cells) == set(scores)
    text = md.read_text()
    for key, values in scores.items():
        mean, sd = statistics.fmean(values), statistics.stdev(values)
        assert cells[key].n == len(values)
        assert cells[key].mean == pytest.approx(mean)
        assert cells[key].sd == pytest.approx(sd)
        assert f"{mean:.1f} ± {sd:.1f} (n={len(values)})" in text
    assert scores["bayes_pomcp", "overall"] and len(scores["bayes_pomcp", "overall"]) == USERS
    assert text.strip() in printed


def test_summary_separates_one_agent_run_with_different_settings() -> None:
    base = {c: "" for c in ex.COLUMNS} | {"agent": "pomcp", "population": "dynamic",
                                          "max_steps": "20", "world_model": "belief"}
    rows = [base | {"n_sims": "10", "score": "1"}, base | {"n_sims": "50", "score": "3"}]
    summary = report.summarise(rows)
    assert summary.agents == ["pomcp (n_sims=10)", "pomcp (n_sims=50)"]
    assert summary.cells["pomcp (n_sims=50)", "dynamic"].mean == 3


def test_plot_writes_png_and_svg(results: Path, tmp_path: Path) -> None:
    out = tmp_path / "figures"
    assert main(["plot", "--csv", str(results), "--out", str(out)]) == 0
    stems = ["figure4", "figure4a_expertise", "figure4b_compliance", "figure4c_dynamic"]
    for stem in stems:
        assert (out / f"{stem}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert "<svg" in (out / f"{stem}.svg").read_text()


def test_compute_writes_its_table(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "computational.csv"
    assert main(["compute", "--out", str(out), "--seeds", "0", "--sims", "10",
                 "--workers", "2"]) == 0
    table = rows_of(out)
    assert tuple(table[0]) == report.COMPUTE_COLUMNS
    assert [(r["map_size"], r["map"], r["max_steps"], r["agent"], r["n_sims"]) for r in table] == [
        ("4x4", "SMALL1", "50", "bayes_pomcp", "10"), ("4x4", "SMALL1", "50", "pomcp", "10"),
        ("8x8", "MAP4", "100", "bayes_pomcp", "10"), ("8x8", "MAP4", "100", "pomcp", "10")]
    episodes = rows_of(tmp_path / "computational_episodes.csv")
    assert len(episodes) == 16 and all(r["episodes"] == "4" for r in table)
    first = [e for e in episodes if e["map"] == "SMALL1" and e["agent"] == "bayes_pomcp"]
    assert float(table[0]["mean_reward"]) == pytest.approx(
        statistics.fmean(float(e["score"]) for e in first), abs=0.005)
    decisions = sum(int(e["decisions"]) for e in first)
    pooled = sum(float(e["mean_decision_ms"]) * int(e["decisions"]) for e in first) / decisions
    assert float(table[0]["mean_decision_ms"]) == pytest.approx(pooled, abs=0.05)
    assert "| 8x8" in capsys.readouterr().out


@pytest.mark.parametrize("command", ["run", "summary", "plot", "compute"])
def test_every_command_has_help_with_an_example(command: str,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main([command, "--help"])
    assert exc.value.code == 0
    assert f"example:\n  python -m backend.simulate {command}" in capsys.readouterr().out
