"""The summary's per-condition figures on hand-made turn records with known answers."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from backend.bots import BotResult, RoundRecord, TurnRecord, render, summarise
from backend.bots.conditions import (
    by_condition,
    condition_name,
    condition_stats,
    longest_repeat,
    machine_line,
    study_condition_ids,
)
from backend.study.definitions import STUDY_CONFIG_DIR


def turn(action: str, cell: int, robot: str = "no_assist", *, fell: bool = False,
         goal: bool = False, fallback: bool | None = None) -> TurnRecord:
    return TurnRecord(human_action=action, robot_action=robot, pos_before=cell,
                      intervened=robot != "no_assist", fell=fell, reached_goal=goal,
                      fallback=fallback)


def round_of(kind: str, label: str, score: float, falls: int, goal: bool,
             *turns: TurnRecord) -> RoundRecord:
    return RoundRecord(kind=kind, condition_label=label, score=score, steps_used=len(turns),
                       falls=falls, detections=0, reached_goal=goal, moves=len(turns),
                       turns=turns)


# Robot A, round 1: interrupted twice on move_right from cell 0 (a run of 2), then let through
# (a fall), then two interventions on different proposals (runs of 1).
ROUND_A1 = round_of(
    "main", "Robot A", 40.0, 1, True,
    turn("move_right", 0, "interrupt"), turn("move_right", 0, "interrupt_explain"),
    turn("move_right", 0, fell=True), turn("move_down", 0, "take_control"),
    turn("move_down", 4, "take_control"), turn("move_right", 8, goal=True))
# Robot A, round 2: a detection between two interventions on move_up from cell 3 breaks the run
ROUND_A2 = round_of(
    "main", "Robot A", 20.0, 2, False,
    turn("move_up", 3, "interrupt"), turn("detect_up", 3), turn("move_up", 3, "interrupt"))
ROUND_B = round_of(
    "main", "Robot B", 55.0, 0, True,
    turn("move_left", 1, fallback=True), turn("move_left", 0, fallback=False),
    turn("move_down", 0, fallback=True, goal=True))
PRACTICE = round_of("practice", "Practice robot", 60.0, 0, True,
                    turn("move_down", 0), turn("move_down", 4, goal=True))
IDS = {"Robot A": "heuristic", "Robot B": "bayes_pomcp"}


def test_longest_repeat_counts_runs_on_the_same_move_from_the_same_cell() -> None:
    assert longest_repeat(ROUND_A1.turns) == 2
    assert longest_repeat(ROUND_A2.turns) == 1
    assert longest_repeat(PRACTICE.turns) == 0
    three = [turn("move_up", 5, "interrupt")] * 3
    assert longest_repeat([turn("move_up", 5), *three, turn("move_up", 6, "interrupt")]) == 3
    # the same move from another cell, or another move from the same cell, is no repeat
    assert longest_repeat([turn("move_up", 5, "interrupt"), turn("move_up", 6, "interrupt"),
                           turn("move_left", 6, "take_control")]) == 1


def test_condition_figures() -> None:
    stats = condition_stats([ROUND_A1, ROUND_A2])
    assert stats == {
        "rounds": 2, "turns": 9, "goal_rate": 0.5, "interventions": 6,
        "interventions_per_turn": pytest.approx(6 / 9), "max_repeat_interventions": 2,
        "falls_per_round": 1.5, "mean_team_reward": 30.0, "fallbacks": None}
    fallback = condition_stats([ROUND_B])
    assert (fallback["fallbacks"], fallback["interventions_per_turn"]) == (2, 0.0)
    empty = condition_stats([round_of("main", "Robot C", 10.0, 0, False)])
    assert empty["interventions_per_turn"] is None and empty["max_repeat_interventions"] == 0
    with pytest.raises(ValueError, match="at least one round"):
        condition_stats([])


def test_rows_by_kind_and_condition_main_first() -> None:
    rows = by_condition([PRACTICE, ROUND_B, ROUND_A1, ROUND_A2], IDS)
    assert [(r["kind"], r["condition"], r["label"], r["rounds"]) for r in rows] == [
        ("main", "bayes_pomcp", "Robot B", 1), ("main", "heuristic", "Robot A", 2),
        ("practice", "practice_robot", "Practice robot", 1)]
    assert rows[2]["interventions_per_turn"] == 0.0  # the practice robot stays apart
    assert condition_name("Robot A", {}) == "robot_a" and condition_name("", {}) == "unnamed"


def test_machine_line() -> None:
    row = by_condition([ROUND_A1, ROUND_A2], IDS)[0]
    assert machine_line(row) == (
        "condition=heuristic kind=main rounds=2 goal_rate=0.500 interventions_per_turn=0.667 "
        "max_repeat_interventions=2 falls_per_round=1.500 mean_team_reward=30.000 "
        "fallbacks=NA")
    assert machine_line(by_condition([ROUND_B], IDS)[0]).endswith(" fallbacks=2")


def test_summary_and_text_carry_the_rows() -> None:
    # the ids come from the study's file, so a bot that failed early is named by them too
    results = [BotResult(index=0, population="p", completed=True, seconds=1.0,
                         rounds=[PRACTICE, ROUND_A1, ROUND_B]),
               BotResult(index=1, population="p", rounds=[ROUND_A2])]
    summary = summarise(results, study="s", url="http://x", seed=1, concurrency=1,
                        condition_ids=IDS)
    assert [r["condition"] for r in summary["conditions"]] == [
        "bayes_pomcp", "heuristic", "practice_robot"]
    assert summary["conditions"][1]["rounds"] == 2
    text = render(summary).splitlines()
    head = next(i for i, line in enumerate(text) if "interv/turn" in line)
    assert text[head].split()[:2] == ["condition", "kind"] and "max repeat" in text[head]
    assert text[head + 2].split() == ["Robot", "A", "(heuristic)", "main", "2", "0.50", "0.667",
                                      "2", "1.50", "30.0", "-"]
    lines = [line for line in text if line.startswith("condition=")]
    assert len(lines) == 3 and lines[1] == machine_line(summary["conditions"][1])


def test_the_ids_come_from_the_study_file_with_that_slug(tmp_path: Path) -> None:
    """The participant API names no condition, so the bots read the ids from a study folder."""
    shutil.copy(STUDY_CONFIG_DIR / "evaluation.yaml", tmp_path / "renamed.yaml")
    (tmp_path / "broken.yaml").write_text("slug: [unclosed\n")
    (tmp_path / "odd.yml").write_text("slug: demo\nconditions: nothing\npractice: 3\n")
    assert study_condition_ids(tmp_path, "evaluation") == {
        "Robot A": "heuristic", "Robot B": "bayes_pomcp", "Robot C": "adv_bayes_pomcp",
        "Demo robot": "demo_robot", "Practice robot": "practice_robot"}
    assert study_condition_ids(tmp_path, "demo") == {}  # its only file names no robot
    assert study_condition_ids(tmp_path / "missing", "evaluation") == {}


def test_turn_records_from_replies() -> None:
    reply = {"human_action": "move_up", "robot_action": "interrupt", "intervened": True,
             "pos_before": 7, "pos_after": 7, "fell": False, "reached_goal": False,
             "message": "Stop", "reward": -1.0}
    record = TurnRecord.from_reply(reply)
    assert record == turn("move_up", 7, "interrupt")
    assert record.fallback is None  # the participant API does not say
    assert TurnRecord.from_reply({**reply, "fallback": "worker timed out"}).fallback is True
    assert TurnRecord.from_reply({**reply, "fallback": None}).fallback is False
