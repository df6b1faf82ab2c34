"""Tables and figures from a simulation results CSV (``experiments.COLUMNS``).

* ``summarise`` / ``summary_markdown``: team reward (the Equation 3 score), mean ± sd per
  agent × population and overall, with episode counts.
* ``plot_figures``: the paper's Figure 4 panels, (a) reward vs expertise ψ, (b) reward vs
  compliance (mean of the Beta), (c) dynamic users by preset; mean ± standard error.
* ``compute_table``: the Computational Analysis table, time per decision and mean reward per
  (map size, agent, n_sims).

If one agent appears with several settings (n_sims, max_steps, world_model) in one file,
its rows are labelled with the settings that differ, so different runs are never averaged.
"""

from __future__ import annotations

import math
import statistics
from collections import defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from backend.simulate.experiments import AGENTS, COMPUTE_MAPS, DYNAMIC_RULES, POPULATIONS

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

Row = dict[str, str]
CONFIG_COLUMNS = ("n_sims", "max_steps", "world_model", "rollout")
OVERALL = "overall"
DISPLAY = {
    "bayes_pomcp": "Bayes-POMCP",
    "adv_bayes_pomcp": "Adv-Bayes-POMCP",
    "pomcp": "POMCP",
    "pomcp_random_walk": "POMCP (random-walk human)",
    "no_assist": "No assist",
    "heuristic_interrupt": "Heuristic (interrupt)",
    "heuristic_take_control": "Heuristic (take control)",
    "heuristic_interrupt_explain": "Heuristic (interrupt + explain)",
    "heuristic_take_control_explain": "Heuristic (take control + explain)",
}


@dataclass(frozen=True)
class Stats:
    n: int
    mean: float
    sd: float | None  # None for a single episode

    @property
    def se(self) -> float:
        return 0.0 if self.sd is None else self.sd / math.sqrt(self.n)

    def __str__(self) -> str:
        sd = "–" if self.sd is None else f"{self.sd:.1f}"
        return f"{self.mean:.1f} ± {sd} (n={self.n})"


def stats(values: Sequence[float]) -> Stats:
    if not values:
        raise ValueError("no values")
    sd = statistics.stdev(values) if len(values) > 1 else None
    return Stats(len(values), statistics.fmean(values), sd)


def agent_labels(rows: Sequence[Row]) -> list[str]:
    """One label per row: the agent, plus the settings that vary for that agent."""
    configs: dict[str, set[tuple[str, ...]]] = defaultdict(set)
    for row in rows:
        configs[row["agent"]].add(tuple(row[c] for c in CONFIG_COLUMNS))
    labels = []
    for row in rows:
        seen = configs[row["agent"]]
        varying = [c for i, c in enumerate(CONFIG_COLUMNS) if len({s[i] for s in seen}) > 1]
        extra = ", ".join(f"{c}={row[c]}" for c in varying)
        labels.append(f"{row['agent']} ({extra})" if extra else row["agent"])
    return labels


def _agent_order(label: str) -> tuple[int, str]:
    agent = label.split(" ", 1)[0]
    return (AGENTS.index(agent) if agent in AGENTS else len(AGENTS), label)


def _population_order(name: str) -> tuple[int, str]:
    known = list(POPULATIONS)
    return (known.index(name) if name in known else len(known), name)


@dataclass(frozen=True)
class Summary:
    agents: list[str]
    populations: list[str]  # the last one is OVERALL
    cells: dict[tuple[str, str], Stats]


def summarise(rows: Sequence[Row]) -> Summary:
    scores: dict[tuple[str, str], list[float]] = defaultdict(list)
    for label, row in zip(agent_labels(rows), rows, strict=True):
        score = float(row["score"])
        scores[label, row["population"]].append(score)
        scores[label, OVERALL].append(score)
    agents = sorted({a for a, _ in scores}, key=_agent_order)
    pops = sorted({p for _, p in scores if p != OVERALL}, key=_population_order)
    cells = {key: stats(values) for key, values in scores.items()}
    return Summary(agents, [*pops, OVERALL], cells)


def markdown_table(header: Sequence[str], body: Iterable[Sequence[str]],
                   numeric_from: int = 1) -> str:
    """A Markdown table padded so it also reads well as plain text."""
    lines = [list(header), *[list(r) for r in body]]
    widths = [max(len(line[i]) for line in lines) for i in range(len(header))]

    def fmt(cells: list[str]) -> str:
        return "| " + " | ".join(c.ljust(w) for c, w in zip(cells, widths, strict=True)) + " |"

    rule = ["-" * w if i < numeric_from else "-" * (w - 1) + ":" for i, w in enumerate(widths)]
    return "\n".join([fmt(lines[0]), fmt(rule), *[fmt(line) for line in lines[1:]]])


def summary_markdown(summary: Summary, source: str = "") -> str:
    body = [[agent, *(str(summary.cells[agent, p]) if (agent, p) in summary.cells else "–"
                      for p in summary.populations)]
            for agent in summary.agents]
    title = "Team reward (Equation 3 score): mean ± sd (n = episodes)"
    if source:
        title += f", from `{source}`"
    return f"{title}\n\n{markdown_table(['agent', *summary.populations], body)}\n"


# --- figures -------------------------------------------------------------------------------
def _by_label(rows: Sequence[Row], population: str) -> dict[str, list[Row]]:
    groups: dict[str, list[Row]] = defaultdict(list)
    for label, row in zip(agent_labels(rows), rows, strict=True):
        if row["population"] == population:
            groups[label].append(row)
    return dict(sorted(groups.items(), key=lambda kv: _agent_order(kv[0])))


def _display(label: str) -> str:
    agent, _, rest = label.partition(" ")
    return DISPLAY.get(agent, agent) + (f" {rest}" if rest else "")


def _beta_mean(row: Row) -> float:
    a, b = float(row["theta_a"]), float(row["theta_b"])
    return a / (a + b)


def _line_panel(ax: Axes, rows: Sequence[Row], population: str, xlabel: str,
                x_of: str, colors: dict[str, str]) -> bool:
    groups = _by_label(rows, population)
    for i, (label, group) in enumerate(groups.items()):
        by_x: dict[float, list[float]] = defaultdict(list)
        for row in group:
            x = float(row["psi"]) if x_of == "psi" else _beta_mean(row)
            by_x[x].append(float(row["score"]))
        xs = sorted(by_x)
        points = [stats(by_x[x]) for x in xs]
        dodge = (i - (len(groups) - 1) / 2) * 0.006  # keeps overlapping error bars apart
        ax.errorbar([x + dodge for x in xs], [p.mean for p in points],
                    yerr=[p.se for p in points], marker="o", capsize=3,
                    color=colors[label], label=_display(label))
    ax.set_xlabel(xlabel)
    ax.set_ylabel("team reward")
    return bool(groups)


def _dynamic_panel(ax: Axes, rows: Sequence[Row], colors: dict[str, str]) -> bool:
    groups = _by_label(rows, "dynamic")
    found = {r["dynamic_rule"] for g in groups.values() for r in g}
    presets = [p for p in DYNAMIC_RULES if p in found] + sorted(found - set(DYNAMIC_RULES))
    width = 0.8 / max(len(groups), 1)
    for i, (label, group) in enumerate(groups.items()):
        xs, means, ses = [], [], []
        for j, preset in enumerate(presets):
            scores = [float(r["score"]) for r in group if r["dynamic_rule"] == preset]
            if scores:
                s = stats(scores)
                xs.append(j - 0.4 + width * (i + 0.5))
                means.append(s.mean)
                ses.append(s.se)
        ax.bar(xs, means, width, yerr=ses, capsize=3, color=colors[label],
               label=_display(label))
    ticks = [p.replace("_", "\n", 1).replace("_", " ") for p in presets]
    ax.set_xticks(range(len(presets)), ticks)
    ax.set_xlabel("dynamic user preset")
    ax.set_ylabel("team reward")
    return bool(groups)


PANELS = (
    ("figure4a_expertise", "(a) Static users: expertise"),
    ("figure4b_compliance", "(b) Static users: compliance"),
    ("figure4c_dynamic", "(c) Dynamic users"),
)


def _colors(rows: Sequence[Row]) -> dict[str, str]:
    # one colour per agent across all panels, even when a panel lacks some agents
    labels = sorted(set(agent_labels(rows)), key=_agent_order)
    return {label: f"C{i % 10}" for i, label in enumerate(labels)}


def _draw(ax: Axes, index: int, rows: Sequence[Row], colors: dict[str, str]) -> bool:
    ax.set_title(PANELS[index][1])
    if index == 0:
        drawn = _line_panel(ax, rows, "expertise", "expertise ψ (= 1 − ε)", "psi", colors)
    elif index == 1:
        drawn = _line_panel(ax, rows, "compliance", "compliance: mean of the Beta", "beta",
                            colors)
    else:
        drawn = _dynamic_panel(ax, rows, colors)
    if drawn:
        ax.grid(alpha=0.3)
    else:
        ax.text(0.5, 0.5, "no episodes", ha="center", va="center", transform=ax.transAxes)
    return drawn


def plot_figures(rows: Sequence[Row], out_dir: Path) -> list[Path]:
    """Write each panel and the combined ``figure4`` as PNG and SVG; return the paths."""
    import matplotlib

    matplotlib.use("Agg")  # files only: never needs a display
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []

    def save(fig: Figure, stem: str) -> None:
        for suffix in ("png", "svg"):
            path = out_dir / f"{stem}.{suffix}"
            fig.savefig(path, dpi=150, bbox_inches="tight")
            written.append(path)
        plt.close(fig)

    colors = _colors(rows)
    fig, axes = plt.subplots(1, 3, figsize=(17, 5.4))
    for i, ax in enumerate(axes):
        _draw(ax, i, rows, colors)
    handles, labels = max((ax.get_legend_handles_labels() for ax in axes),
                          key=lambda hl: len(hl[1]))
    fig.tight_layout(rect=(0, 0.1, 1, 1))  # leave the bottom strip for the shared legend
    if labels:
        fig.legend(handles, labels, loc="lower center", ncol=min(len(labels), 5),
                   bbox_to_anchor=(0.5, 0.0), frameon=False)
    save(fig, "figure4")
    for i, (stem, _) in enumerate(PANELS):
        fig, ax = plt.subplots(figsize=(6.4, 4.8))
        if _draw(ax, i, rows, colors):
            ax.legend(fontsize="small")
        save(fig, stem)
    return written


# --- computational analysis ----------------------------------------------------------------
COMPUTE_COLUMNS = ("map_size", "map", "max_steps", "agent", "n_sims", "episodes", "decisions",
                   "mean_decision_ms", "mean_reward", "sd_reward")


def compute_table(rows: Sequence[Row]) -> list[Row]:
    """One row per (map, agent, n_sims); time per decision is pooled over all decisions."""
    sizes = {name: size for size, name, _ in COMPUTE_MAPS}
    order = [name for _, name, _ in COMPUTE_MAPS]
    groups: dict[tuple[str, str, str, str], list[Row]] = defaultdict(list)
    for row in rows:
        groups[row["map"], row["max_steps"], row["agent"], row["n_sims"]].append(row)

    def key(k: tuple[str, str, str, str]) -> tuple[int, str, int, tuple[int, str], int]:
        name, steps, agent, sims = k
        rank = order.index(name) if name in order else len(order)
        return (rank, name, int(steps), _agent_order(agent), int(sims or 0))

    table = []
    for k in sorted(groups, key=key):
        name, steps, agent, sims = k
        group = groups[k]
        decisions = sum(int(r["decisions"]) for r in group)
        total_ms = sum(float(r["mean_decision_ms"] or 0) * int(r["decisions"]) for r in group)
        reward = stats([float(r["score"]) for r in group])
        table.append({
            "map_size": sizes.get(name, ""), "map": name, "max_steps": steps, "agent": agent,
            "n_sims": sims, "episodes": str(reward.n), "decisions": str(decisions),
            "mean_decision_ms": f"{total_ms / decisions:.1f}" if decisions else "",
            "mean_reward": f"{reward.mean:.2f}",
            "sd_reward": "" if reward.sd is None else f"{reward.sd:.2f}",
        })
    return table


def compute_markdown(table: Sequence[Row]) -> str:
    body = [[r[c] for c in COMPUTE_COLUMNS] for r in table]
    return markdown_table(COMPUTE_COLUMNS, body, numeric_from=4) + "\n"
