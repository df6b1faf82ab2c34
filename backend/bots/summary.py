"""What a bot run found, as a JSON-ready dict and as text.

Rewards count every finished main round, including those of bots that failed later: they are
in the database too, so the summary and the data agree. The per-condition figures (goal rate,
interventions per turn, repeated interventions, ...) are computed in ``conditions.py``.
"""

from __future__ import annotations

import statistics
from collections import defaultdict
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from backend.bots.client import BotResult
from backend.bots.conditions import by_condition, machine_line, table_lines

MESSAGES_PER_ERROR = 3


def summarise(results: Sequence[BotResult], *, study: str, url: str, seed: int,
              concurrency: int, condition_ids: Mapping[str, str] | None = None,
              ) -> dict[str, Any]:
    """``condition_ids`` (label -> id, ``conditions.study_condition_ids``) names the rows;
    the participant API itself names no condition."""
    ids = dict(condition_ids or {})
    completed = [r for r in results if r.completed]
    times = [r.seconds for r in completed]
    rounds = [rd for r in results for rd in r.rounds]
    populations: dict[str, list[BotResult]] = defaultdict(list)
    for result in results:
        populations[result.population].append(result)
    return {
        "study": study, "url": url, "seed": seed, "concurrency": concurrency,
        "participants": len(results), "completed": len(completed),
        "failed": len(results) - len(completed),
        "errors": _errors(results),
        "completion_s": {"median": statistics.median(times) if times else None,
                         "max": max(times) if times else None},
        "moves": {"total": sum(r.moves for r in results),
                  "per_participant": (sum(r.moves for r in results) / len(results)
                                      if results else None)},
        "rounds": {"finished": len(rounds), "main": sum(rd.kind == "main" for rd in rounds)},
        "reward_by_condition": _rewards(results, ids),
        "conditions": by_condition(rounds, ids),
        "populations": {spec: {"participants": len(group),
                               "completed": sum(r.completed for r in group),
                               "failed": sum(not r.completed for r in group),
                               "moves": sum(r.moves for r in group),
                               "reward_by_condition": _rewards(group, ids)}
                        for spec, group in populations.items()},
    }


def _errors(results: Iterable[BotResult]) -> list[dict[str, Any]]:
    counts: dict[str, int] = defaultdict(int)
    messages: dict[str, list[str]] = defaultdict(list)
    for result in results:
        if result.failure is None:
            continue
        kind, message = result.failure.kind, result.failure.message
        counts[kind] += 1
        if message not in messages[kind] and len(messages[kind]) < MESSAGES_PER_ERROR:
            messages[kind].append(message)
    return [{"kind": kind, "count": counts[kind], "messages": messages[kind]}
            for kind in sorted(counts, key=lambda k: (-counts[k], k))]


def _rewards(results: Iterable[BotResult], ids: Mapping[str, str]) -> dict[str, dict[str, Any]]:
    scores: dict[str, list[float]] = defaultdict(list)
    for result in results:
        for round_ in result.rounds:
            if round_.kind == "main":
                scores[round_.condition_label].append(round_.score)
    return {label: {"condition_id": ids.get(label), "n": len(values),
                    "mean": statistics.fmean(values),
                    "sd": statistics.stdev(values) if len(values) > 1 else None}
            for label, values in sorted(scores.items())}


# --- text ----------------------------------------------------------------------------------
def _num(value: float | None, digits: int = 1) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def _reward_lines(rewards: dict[str, dict[str, Any]], indent: str) -> list[str]:
    if not rewards:
        return [f"{indent}(no finished main rounds)"]
    names = {label: f"{label} ({row['condition_id']})" if row["condition_id"] else label
             for label, row in rewards.items()}
    width = max(len("condition"), *(len(n) for n in names.values()))
    lines = [f"{indent}{'condition':<{width}}  {'mean':>7}  {'sd':>6}  {'n':>4}"]
    for label, row in rewards.items():
        lines.append(f"{indent}{names[label]:<{width}}  {_num(row['mean']):>7}  "
                     f"{_num(row['sd']):>6}  {row['n']:>4}")
    return lines


def _completion_line(times: dict[str, float | None]) -> str:
    if times["median"] is None or times["max"] is None:
        return "completion time: - (no bot completed)"
    return f"completion time: median {times['median']:.1f} s, max {times['max']:.1f} s"


def render(summary: dict[str, Any]) -> str:
    s = summary
    lines = [
        f"bots: study {s['study']} at {s['url']}, seed {s['seed']}, "
        f"{s['participants']} participant(s), concurrency {s['concurrency']}",
        f"completed {s['completed']}, failed {s['failed']}",
        _completion_line(s["completion_s"]),
        f"moves: {s['moves']['total']} ({_num(s['moves']['per_participant'])} per participant)",
        f"rounds finished: {s['rounds']['finished']} ({s['rounds']['main']} main)",
        "team reward by condition (main rounds):",
        *_reward_lines(s["reward_by_condition"], "  "),
        "by condition and round kind (effective interventions; max repeat: the longest run",
        "of interventions on the same move from the same cell):",
        *table_lines(s["conditions"], "  "),
        *(machine_line(row) for row in s["conditions"]),
    ]
    if len(s["populations"]) > 1:
        lines.append("by population:")
        for spec, group in s["populations"].items():
            lines.append(f"  {spec}: {group['participants']} participant(s), "
                         f"{group['completed']} completed, {group['failed']} failed, "
                         f"{group['moves']} moves")
            lines += _reward_lines(group["reward_by_condition"], "    ")
    if s["errors"]:
        lines.append("errors:")
        for error in s["errors"]:
            lines.append(f"  {error['kind']}: {error['count']}")
            lines += [f"    - {message}" for message in error["messages"]]
    return "\n".join(lines)
