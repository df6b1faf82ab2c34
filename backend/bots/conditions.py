"""How each robot condition played with the bots: goal rate, interventions per turn, repeats.

Rounds are grouped by kind and condition: main rounds by the condition's id, demo and practice
rounds apart, so a ``no_assist`` practice robot never dilutes a main condition's intervention
rate. The participant API names no condition (only labels), so the ids come from the study's
file in a local study folder (``study_condition_ids``); a label it does not name is named by
its slug (``"Demo robot"`` -> ``demo_robot``).

Every figure comes from the participant-facing replies the bots saw (``records.py``): the round
totals from the final board, the per-turn figures from the turn replies.
"""

from __future__ import annotations

import re
import statistics
from collections import defaultdict
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from backend.bots.records import RoundRecord, TurnRecord

KIND_ORDER = ("main", "practice", "demo")  # the comparison first, the warm-up rounds after
LINE_FIELDS = ("rounds", "goal_rate", "interventions_per_turn", "max_repeat_interventions",
               "falls_per_round", "mean_team_reward", "fallbacks")


def study_condition_ids(study_dir: Path, slug: str) -> dict[str, str]:
    """Label -> condition id of every robot of the study ``slug`` (its conditions and the
    demo and practice robots written inline), read from its file in ``study_dir`` as plain
    YAML: a bot uses no server code. Empty when no readable file there has that slug."""
    for path in sorted([*study_dir.glob("*.yaml"), *study_dir.glob("*.yml")]):
        try:
            doc = yaml.safe_load(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, yaml.YAMLError):
            continue
        if isinstance(doc, dict) and doc.get("slug") == slug:
            practice = doc.get("practice")
            warmups = [doc.get("demo"), *(practice if isinstance(practice, list) else [])]
            declared = doc.get("conditions")
            robots = [*(declared if isinstance(declared, list) else []),
                      *(w.get("condition") for w in warmups if isinstance(w, dict))]
            return {str(r["label"]): str(r["id"]) for r in robots
                    if isinstance(r, dict) and "label" in r and "id" in r}
    return {}


def condition_name(label: str, ids: Mapping[str, str]) -> str:
    known = ids.get(label)
    if known:
        return known
    return re.sub(r"[^a-z0-9]+", "_", label.lower()).strip("_") or "unnamed"


def longest_repeat(turns: Sequence[TurnRecord]) -> int:
    """The longest run of interventions on the same proposal: turns in a row on which the
    robot intervened, each on the same move from the same cell as the turn before. A lone
    intervention is a run of 1; 0 when the robot never intervened."""
    best = run = 0
    previous: TurnRecord | None = None
    for turn in turns:
        if not turn.intervened:
            run = 0
        elif (previous is not None and previous.intervened
              and (previous.pos_before, previous.human_action)
              == (turn.pos_before, turn.human_action)):
            run += 1
        else:
            run = 1
        best = max(best, run)
        previous = turn
    return best


def condition_stats(rounds: Sequence[RoundRecord]) -> dict[str, Any]:
    """The figures for one group of finished rounds (at least one)."""
    if not rounds:
        raise ValueError("condition_stats needs at least one round")
    turns = [t for r in rounds for t in r.turns]
    interventions = sum(t.intervened for t in turns)
    flags = [t.fallback for t in turns if t.fallback is not None]
    return {
        "rounds": len(rounds),
        "turns": len(turns),
        "goal_rate": sum(r.reached_goal for r in rounds) / len(rounds),
        "interventions": interventions,
        "interventions_per_turn": interventions / len(turns) if turns else None,
        # runs never cross rounds: each round starts with a free move
        "max_repeat_interventions": max(longest_repeat(r.turns) for r in rounds),
        "falls_per_round": sum(r.falls for r in rounds) / len(rounds),
        "mean_team_reward": statistics.fmean(r.score for r in rounds),
        # None, not 0, when no reply said: "no fallback" would claim what the bots cannot see
        "fallbacks": sum(flags) if flags else None,
    }


def by_condition(rounds: Iterable[RoundRecord], ids: Mapping[str, str]) -> list[dict[str, Any]]:
    """One row per (kind, condition), main rounds first, then by condition name."""
    groups: dict[tuple[str, str], list[RoundRecord]] = defaultdict(list)
    for round_ in rounds:
        groups[(round_.kind, round_.condition_label)].append(round_)
    rows = [{"condition": condition_name(label, ids), "label": label, "kind": kind,
             **condition_stats(group)} for (kind, label), group in groups.items()]

    def order(row: dict[str, Any]) -> tuple[int, str, str]:
        kind = row["kind"]
        rank = KIND_ORDER.index(kind) if kind in KIND_ORDER else len(KIND_ORDER)
        return rank, kind, row["condition"]

    return sorted(rows, key=order)


# --- text ----------------------------------------------------------------------------------
def _value(value: Any) -> str:
    if value is None:
        return "NA"  # what R's read.table and pandas read as missing
    if isinstance(value, float):
        return f"{value:.3f}"
    return str(value)


def machine_line(row: Mapping[str, Any]) -> str:
    """``condition=<id> kind=<kind> rounds=<n> goal_rate=<f> ...``: one line, no spaces in
    any value, so ``grep '^condition='`` and a split on spaces and ``=`` read it."""
    parts = [f"condition={row['condition']}", f"kind={row['kind']}"]
    return " ".join(parts + [f"{name}={_value(row[name])}" for name in LINE_FIELDS])


_COLUMNS = (("rounds", "rounds", 6), ("goal", "goal_rate", 5),
            ("interv/turn", "interventions_per_turn", 11),
            ("max repeat", "max_repeat_interventions", 10),
            ("falls/round", "falls_per_round", 11), ("reward", "mean_team_reward", 7),
            ("fallbacks", "fallbacks", 9))


def _cell(key: str, value: Any) -> str:
    if value is None:
        return "-"
    if key == "mean_team_reward":
        return f"{value:.1f}"
    if key in ("goal_rate", "falls_per_round"):
        return f"{value:.2f}"
    return f"{value:.3f}" if isinstance(value, float) else str(value)


def table_lines(rows: Sequence[Mapping[str, Any]], indent: str = "  ") -> list[str]:
    if not rows:
        return [f"{indent}(no finished rounds)"]
    names = [f"{r['label']} ({r['condition']})" if r["label"] else str(r["condition"])
             for r in rows]
    width = max(len("condition"), *(len(n) for n in names))
    head = f"{indent}{'condition':<{width}}  {'kind':<8}" + "".join(
        f"  {title:>{size}}" for title, _, size in _COLUMNS)
    lines = [head]
    for name, row in zip(names, rows, strict=True):
        lines.append(f"{indent}{name:<{width}}  {row['kind']:<8}" + "".join(
            f"  {_cell(key, row[key]):>{size}}" for _, key, size in _COLUMNS))
    return lines
