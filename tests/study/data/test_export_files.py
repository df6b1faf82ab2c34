"""The export's standard forms and new files, on SQLite and PostgreSQL: the Psych-DS dataset,
every CSV checked by frictionless against Table Schemas made here from codebook.csv, pandas and
R reading the files, the wide file against the long ones, the participant's knowledge in
steps.csv against the steps' revealed cells, what participants waited, and the bonus files."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from collections.abc import Iterator
from decimal import ROUND_HALF_UP, Decimal
from pathlib import Path
from typing import Any

import pandas as pd
import pytest
from frictionless import Package, Resource, Schema
from frictionless.formats import CsvControl
from sqlalchemy import select

from backend.db.models import Step
from backend.domain.grid import Direction, cells_of
from backend.study.data.export import PSYCHDS_TABLES, write_directory
from backend.study.data.psychds import data_file_name
from backend.study.decisions.engine import grid_for
from tests.dbs import BACKENDS
from tests.study.data.dataset import (
    BONUS,
    COMPLETED,
    HOLD_S,
    PROLIFIC_PID,
    Walked,
    files_in,
    read_csv,
    walked_study,
)

PSYCHDS_NAME = re.compile(r"^([a-z]+-[a-zA-Z0-9]+)(_[a-z]+-[a-zA-Z0-9]+)*_data\.csv$")
OFFICIAL_KEYWORDS = {"study", "site", "subject", "session", "task", "condition", "trial",
                     "stimulus", "description"}
FLAT = {data_file_name("demo", table): f"{table}.csv" for table in PSYCHDS_TABLES}
TYPES = {"integer": "integer", "number": "number", "string": "string", "boolean": "boolean",
         "datetime": "datetime"}


@pytest.fixture(scope="module", params=BACKENDS)
def exported(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
             ) -> Iterator[tuple[Walked, Path]]:
    tmp = tmp_path_factory.mktemp(f"files-{request.param}")
    for walked in walked_study(request.param, tmp):
        with walked.sessions() as session:
            write_directory(session, "demo", tmp / "out")
        yield walked, tmp / "out"


def cells(text: str) -> set[int]:
    return {int(c) for c in text.split(";")} if text else set()


# --- Psych-DS and frictionless --------------------------------------------------------------
def test_the_psych_ds_dataset_names_and_describes_every_data_file(
        exported: tuple[Walked, Path]) -> None:
    _, out = exported
    description = json.loads((out / "dataset_description.json").read_text())
    assert description["@context"] == "https://schema.org/"
    assert description["@type"] == "Dataset"
    for key in ("name", "description", "schemaVersion"):
        assert isinstance(description[key], str) and description[key], key
    data_files = sorted((out / "data").glob("*.csv"))
    assert len(data_files) == 9
    columns: set[str] = set()
    for path in data_files:
        assert PSYCHDS_NAME.match(path.name), path.name
        keys = {pair.split("-")[0] for pair in path.name.removesuffix("_data.csv").split("_")}
        assert keys <= OFFICIAL_KEYWORDS, path.name
        header = list(pd.read_csv(path, nrows=0).columns)
        columns |= set(header)
        sidecar = json.loads(path.with_suffix(".json").read_text())
        assert [v["name"] for v in sidecar["variableMeasured"]] == header
        flat = out / FLAT[f"data/{path.name}"]
        assert path.read_bytes() == flat.read_bytes(), path.name
    measured = {v["name"]: v for v in description["variableMeasured"]}
    assert set(measured) == columns  # every column listed, nothing listed that is absent
    assert all(v["@type"] == "PropertyValue" and v["description"] for v in measured.values())
    book = {(r["file"], r["column"]): r for r in read_csv(out / "codebook.csv")}
    for file in ("rounds", "events", "pages"):  # one name, three meanings
        assert f"in {file}.csv: " in measured["kind"]["description"]
    levels = [lvl["value"] for lvl in measured["human_action"]["valueReference"]]
    assert levels == book[("steps.csv", "human_action")]["allowed_values"].split(";")
    assert measured["duration_s"]["description"]  # participants and rounds: merged
    assert measured["score_total"]["unitText"] == "points"
    ignored = (out / ".psychdsignore").read_text().split("\n")
    root_files = {p.name for p in out.iterdir() if p.is_file()} - {".psychdsignore"}
    assert root_files - set(ignored) == {"dataset_description.json"}


def schema_from_codebook(book: list[dict[str, str]], file: str) -> Schema:
    """A Table Schema made from codebook.csv alone: types, required, allowed values."""
    fields = []
    for row in (r for r in book if r["file"] == file):
        spec: dict[str, Any] = {"name": row["column"], "type": TYPES[row["type"]]}
        constraints: dict[str, Any] = {}
        if row["required"] == "true":
            constraints["required"] = True
        if row["type"] == "boolean":
            spec.update(trueValues=["true"], falseValues=["false"])
        elif row["allowed_values"]:
            constraints["enum"] = row["allowed_values"].split(";")
        if row["type"] == "datetime":
            spec["format"] = "%Y-%m-%dT%H:%M:%SZ"
        if constraints:
            spec["constraints"] = constraints
        fields.append(spec)
    return Schema.from_descriptor({"fields": fields, "missingValues": [""]})


def validate(path: Path, schema: Schema) -> Any:
    control = CsvControl(delimiter=",", quote_char='"')  # lists hold ';': no guessing
    return Resource(path=path.name, basepath=str(path.parent), schema=schema,
                    control=control).validate()


def test_frictionless_finds_every_csv_as_its_codebook_says(
        exported: tuple[Walked, Path], tmp_path: Path) -> None:
    _, out = exported
    book = read_csv(out / "codebook.csv")
    files = sorted({r["file"] for r in book} - {"bonus_prolific.csv"})
    for file in files:
        report = validate(out / file, schema_from_codebook(book, file))
        assert report.valid, (file, report.flatten(["rowNumber", "fieldName", "note"]))
    assert validate(out / "bonus_prolific.csv", schema_from_codebook(
        [{**r, "file": "x"} for r in book if r["file"] == "bonus_prolific.csv"], "x")
    ).valid is False  # headerless: its first line is data, not the column names
    package = Package(str(out / "datapackage.json"))
    assert package.validate().valid
    # a cell the codebook does not allow, a fraction in an integer column, an empty key
    lines = (out / "rounds.csv").read_bytes().decode("utf-8").split("\r\n")
    header = lines[0].split(",")
    broken = lines[1].split(",")
    broken[header.index("kind")] = "bonus_round"
    broken[header.index("seed")] = "1.5"
    broken[header.index("round_number")] = ""
    bad = tmp_path / "rounds.csv"
    bad.write_bytes("\r\n".join([lines[0], ",".join(broken), *lines[2:]]).encode("utf-8"))
    report = validate(bad, schema_from_codebook(book, "rounds.csv"))
    assert not report.valid
    flagged = {(e[0], e[1]) for e in report.flatten(["fieldName", "type"])}
    assert {("kind", "constraint-error"), ("seed", "type-error"),
            ("round_number", "constraint-error")} <= flagged, flagged
    for name in files_in(out):  # the package too refuses a step of a round not exported
        if "/" not in name and name != "datapackage.json":
            (tmp_path / name).write_bytes((out / name).read_bytes())
    steps = (tmp_path / "steps.csv").read_bytes().decode("utf-8").split("\r\n")
    fields = steps[1].split(",")
    fields[1] = "999999"
    (tmp_path / "steps.csv").write_bytes(
        "\r\n".join([steps[0], ",".join(fields), *steps[2:]]).encode("utf-8"))
    shutil.copy(out / "datapackage.json", tmp_path / "datapackage.json")
    broken_package = Package(str(tmp_path / "datapackage.json")).validate()
    assert not broken_package.valid
    assert "foreign-key" in {e[0] for e in broken_package.flatten(["type"])}


R_SHAPES = """
files <- commandArgs(trailingOnly = TRUE)
for (f in files) {
  d <- read.csv(f, encoding = "UTF-8", na.strings = "")
  cat(basename(f), nrow(d), ncol(d), paste(names(d)[sapply(d, is.numeric)], collapse = ","),
      "\\n", sep = "\\t")
}
"""


def test_pandas_and_r_read_the_new_files_without_options(
        exported: tuple[Walked, Path]) -> None:
    _, out = exported
    names = ["participants_wide.csv", "instruments.csv", "erasures.csv", "bonus.csv",
             "codebook.csv", *(f"data/{p.name}" for p in (out / "data").glob("*.csv"))]
    frames = {Path(n).name: pd.read_csv(out / n) for n in names}
    rscript = shutil.which("Rscript")
    assert rscript, "Rscript is missing: install r-base-core (.ci/run does)"
    reply = subprocess.run([rscript, "--vanilla", "-e", R_SHAPES, *(str(out / n) for n in names)],
                           capture_output=True, text=True, timeout=120, check=True)
    seen = {}
    for line in reply.stdout.strip().splitlines():
        name, rows, cols, numeric = [*line.split("\t"), ""][:4]
        seen[name] = (int(rows), int(cols), set(filter(None, numeric.split(","))))
    for name, frame in frames.items():
        assert seen[name][:2] == frame.shape, name
    assert {"score_total", "counterbalance_cell", "goals"} <= seen["participants_wide.csv"][2]
    assert {"score", "bonus"} <= seen["bonus.csv"][2]
    assert {"points", "min_value"} <= seen["instruments.csv"][2]
    items = frames["instruments.csv"]
    trust = items[(items.instrument == "trust") & ~items.attention_check]
    assert list(trust.item_id) == ["predictable", "dependable", "faith_future", "overall"]
    labels = json.loads(trust.answer_labels_json.iloc[0])
    assert labels == {"1": "Strongly disagree", "2": "Disagree",
                      "3": "Neither agree nor disagree", "4": "Agree", "5": "Strongly agree"}
    nars = items[items.instrument == "nars"].set_index("item_id")
    assert bool(nars.loc["nars_01", "reverse_keyed"]) and not nars.loc["nars_02",
                                                                       "reverse_keyed"]
    checks = items[items.attention_check].set_index("item_id")
    assert set(checks.index) == {"attention_pre", "attention_round_1"}
    assert str(checks.loc["attention_round_1", "correct_answer"]) == "2"
    assert not checks.in_scale_score.any()


# --- the wide file ---------------------------------------------------------------------------
def test_the_wide_file_sums_up_the_long_ones(exported: tuple[Walked, Path]) -> None:
    walked, out = exported
    wide = pd.read_csv(out / "participants_wide.csv").set_index("participant_id")
    people = pd.read_csv(out / "participants.csv").set_index("participant_id")
    assert set(wide.index) == set(people.index)
    assert (wide.status == people.status.loc[wide.index]).all()
    rounds = pd.read_csv(out / "rounds.csv")
    main = rounds[(rounds.kind == "main") & (rounds.status == "finished")]
    scores = pd.read_csv(out / "questionnaire_scores.csv")
    ranks = pd.read_csv(out / "rankings.csv")
    conditions = ["interrupt_explain", "bayes_pomcp"]
    me = walked.ids["@evil"]
    assert wide.loc[me, "nars_pre_study"] == pytest.approx(scores[
        (scores.participant_id == me) & (scores.scale == "nars")].score.iloc[0])
    checked = 0
    for pid, row in wide.iterrows():
        mine = main[main.participant_id == pid]
        assert row.main_rounds_finished == len(mine)
        assert row.goals == int(mine.reached_goal.sum())
        if len(mine):
            assert row.score_total == pytest.approx(mine.score.sum())
            checked += 1
        for c in conditions:
            of_c = mine[mine.condition_id == c]
            assert row[f"rounds_{c}"] == len(of_c)
            if len(of_c):
                assert row[f"score_mean_{c}"] == pytest.approx(of_c.score.mean())
                assert row[f"falls_mean_{c}"] == pytest.approx(of_c.falls.mean())
                assert row[f"goal_rate_{c}"] == pytest.approx(of_c.reached_goal.mean())
                trust = scores[(scores.participant_id == pid) & (scores.scale == "trust")
                               & (scores.condition_id == c)]
                assert row[f"trust_{c}"] == pytest.approx(trust.score.mean())
            else:
                assert pd.isna(row[f"score_mean_{c}"])
            rank = ranks[(ranks.participant_id == pid) & (ranks.condition_id == c)]
            assert (pd.isna(row[f"rank_{c}"]) if rank.empty
                    else row[f"rank_{c}"] == rank["rank"].iloc[0])
    assert checked >= len(COMPLETED)


# --- what the participant saw and waited -----------------------------------------------------
def test_the_steps_say_what_the_participant_knew_and_never_the_hidden_map(
        exported: tuple[Walked, Path]) -> None:
    walked, out = exported
    rounds = {r["round_id"]: r for r in read_csv(out / "rounds.csv")}
    with walked.sessions() as session:
        revealed = {str(s.id): set(s.revealed) for s in session.scalars(select(Step))}
    seen_kinds: set[str] = set()
    known_so_far: dict[str, set[int]] = {}
    for step in read_csv(out / "steps.csv"):
        round_ = rounds[step["round_id"]]
        grid = grid_for(round_["map_name"])
        holes = set(cells_of(grid.layout.holes))
        assert cells(round_["hole_cells"]) == holes
        start = int(round_["start_cell"])
        known = known_so_far.setdefault(step["round_id"], {start})
        slippery, safe = cells(step["known_slippery_before"]), cells(step["known_safe_before"])
        looks = cells(step["looks_slippery_before"])
        # what the participant knew is what the earlier turns revealed, holes aside
        assert slippery | safe == known - holes, step["step_id"]
        assert slippery <= set(cells_of(grid.slippery))
        assert not safe & set(cells_of(grid.slippery))
        assert not looks & known and looks <= set(cells_of(grid.human_perceived_slippery))
        cols = int(round_["map_cols"])
        d_row, d_col = Direction[step["human_action"].split("_")[1].upper()].delta
        row, col = divmod(int(step["pos_before"]), cols)
        inside = 0 <= row + d_row < int(round_["map_rows"]) and 0 <= col + d_col < cols
        target = (row + d_row) * cols + col + d_col if inside else None
        assert step["target_cell"] == ("" if target is None else str(target))
        kind = step["target_known_as"]
        seen_kinds.add(kind)
        assert kind == ("off_map" if target is None else "goal" if target == grid.layout.goal
                        else "hole" if target in holes else "known_slippery"
                        if target in slippery else "known_safe" if target in safe
                        else "looks_slippery" if target in looks else "unknown")
        known |= revealed[step["step_id"]]
    assert {"known_safe", "unknown"} <= seen_kinds


def test_decision_ms_is_the_robot_and_response_ms_what_the_participant_waited(
        exported: tuple[Walked, Path]) -> None:
    _, out = exported
    rounds = {r["round_id"]: r for r in read_csv(out / "rounds.csv")}
    held = free = 0
    for step in read_csv(out / "steps.csv"):
        decision, response = float(step["decision_ms"]), float(step["response_ms"])
        assert response + 0.5 >= decision  # the wait includes the robot's own work
        if rounds[step["round_id"]]["condition_id"] == "demo_robot":
            assert response >= HOLD_S * 1000 > 5 * decision  # the hold, not the robot
            held += 1
        else:
            free += 1
    assert held and free


# --- the bonus -------------------------------------------------------------------------------
def expected_bonus(score: float) -> Decimal:
    raw = Decimal(str(BONUS["base"])) + Decimal(str(BONUS["per_point"])) * Decimal(repr(score))
    raw = min(max(raw, Decimal(str(BONUS["min"]))), Decimal(str(BONUS["max"])))
    return raw.quantize(Decimal("0.01"), rounding=ROUND_HALF_UP)


def test_the_bonus_files_pay_completed_participants_by_the_rule(
        exported: tuple[Walked, Path]) -> None:
    walked, out = exported
    bonus = pd.read_csv(out / "bonus.csv", dtype={"participant_id": str})
    assert set(bonus.participant_id) == walked.included(*COMPLETED)  # no bot, pilot,
    rounds = pd.read_csv(out / "rounds.csv")                          # excluded, erased
    main = rounds[(rounds.kind == "main") & (rounds.status == "finished")]
    for row in bonus.itertuples():
        score = main[main.participant_id == row.participant_id].score.sum()
        assert row.score == pytest.approx(score) and row.measure == "total_score"
        assert f"{row.bonus:.2f}" == str(expected_bonus(float(score)))
        assert row.currency == "GBP"
    by_pid = bonus.set_index("participant_id")
    assert by_pid.loc[walked.ids[PROLIFIC_PID], "listed_for_prolific"]
    for pid in ("pid-plain", "@evil"):
        assert by_pid.loc[walked.ids[pid], "not_listed_reason"] == "not_a_prolific_id"
    text = (out / "bonus_prolific.csv").read_bytes().decode("utf-8")
    amount = by_pid.loc[walked.ids[PROLIFIC_PID], "bonus"]
    assert text == f"{PROLIFIC_PID},{amount:.2f}\r\n"
    lines = pd.read_csv(out / "bonus_prolific.csv", header=None, dtype=str)
    assert lines.shape == (1, 2) and re.fullmatch(r"\d+\.\d\d", lines.iloc[0, 1])
