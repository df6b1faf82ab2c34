"""Simulation experiments: ``python -m backend.simulate {run,summary,plot,compute}``.

Each subcommand has ``--help`` with an example. ``run`` and ``compute`` are resumable: rerun
the same command after an interruption and only the missing episodes are played.
"""

from __future__ import annotations

import argparse
import csv
import sys
from collections.abc import Sequence
from pathlib import Path

from backend.planning.team_model import ROLLOUTS
from backend.simulate import experiments as ex
from backend.simulate import report
from backend.simulate.runner import CsvError, RunReport, read_rows, run_episodes

EXIT_USAGE = 2
EXIT_INTERRUPTED = 130


def _positive(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def _command(commands: argparse._SubParsersAction[argparse.ArgumentParser], name: str,
             summary: str, example: str) -> argparse.ArgumentParser:
    return commands.add_parser(
        name, help=summary, description=summary, epilog=f"example:\n  {example}",
        formatter_class=argparse.RawDescriptionHelpFormatter)


def _pool_options(parser: argparse.ArgumentParser, seeds: Sequence[int]) -> None:
    parser.add_argument("--seeds", nargs="+", type=int, default=list(seeds), metavar="N",
                        help=f"experiment seeds (default: {' '.join(map(str, seeds))})")
    parser.add_argument("--workers", type=_positive, default=2,
                        help="worker processes (default: 2)")
    parser.add_argument("--world-model", choices=ex.WORLD_MODELS, default="belief",
                        help="the worlds the planners simulate: sampled from the robot's "
                             "belief about the map (default), the robot's beliefs taken as "
                             "the truth, or the true map (the original code's shortcut)")
    parser.add_argument("--rollout", choices=ROLLOUTS, default=ex.DEFAULT_ROLLOUT,
                        help="how the planners value new leaves: a closed-form estimate "
                             "(default), or rollouts with uniformly random robot answers (the "
                             "paper's) or with no-assist")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m backend.simulate", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    run = _command(commands, "run", "play the simulation study and append to a CSV",
                   "python -m backend.simulate run --out results/simulations.csv "
                   "--agents bayes_pomcp heuristic_interrupt --maps MAP4 --seeds 0 --sims 100")
    run.add_argument("--out", type=Path, default=Path("results/simulations.csv"),
                     help="results CSV, created or resumed (default: %(default)s)")
    run.add_argument("--agents", nargs="+", default=list(ex.DEFAULT_AGENTS), metavar="AGENT",
                     help=f"robot policies (default: {' '.join(ex.DEFAULT_AGENTS)}; "
                          f"valid: {', '.join(ex.AGENTS)})")
    run.add_argument("--maps", nargs="+", default=list(ex.DEFAULT_MAPS), metavar="MAP",
                     help=f"map names (default: {' '.join(ex.DEFAULT_MAPS)})")
    run.add_argument("--populations", nargs="+", default=list(ex.POPULATIONS), metavar="POP",
                     help=f"simulated-human populations (default and valid: "
                          f"{' '.join(ex.POPULATIONS)})")
    run.add_argument("--sims", type=_positive, default=500,
                     help="planner simulations per decision (default: 500)")
    run.add_argument("--max-steps", type=_positive, default=80,
                     help="step budget of a round (default: 80)")
    _pool_options(run, ex.DEFAULT_SEEDS)

    summary = _command(commands, "summary", "team reward per agent and population",
                       "python -m backend.simulate summary --csv results/simulations.csv "
                       "--markdown results/summary.md")
    summary.add_argument("--csv", type=Path, default=Path("results/simulations.csv"),
                         help="results CSV (default: %(default)s)")
    summary.add_argument("--markdown", type=Path, help="also write the table to this file")

    plot = _command(commands, "plot", "draw Figure 4 (PNG and SVG)",
                    "python -m backend.simulate plot --csv results/simulations.csv "
                    "--out results/figures/")
    plot.add_argument("--csv", type=Path, default=Path("results/simulations.csv"),
                      help="results CSV (default: %(default)s)")
    plot.add_argument("--out", type=Path, default=Path("results/figures"),
                      help="folder for the figures (default: %(default)s)")

    compute = _command(
        commands, "compute",
        "Computational Analysis: time per decision and reward, 4x4 and 8x8 maps",
        "python -m backend.simulate compute --out results/computational.csv --seeds 0 2 4")
    compute.add_argument("--out", type=Path, default=Path("results/computational.csv"),
                         help="table CSV (default: %(default)s)")
    compute.add_argument("--episodes", type=Path,
                         help="per-episode CSV, resumable (default: <out>_episodes.csv)")
    compute.add_argument("--sims", nargs="+", type=_positive, default=list(ex.COMPUTE_SIMS),
                         metavar="N", help="planner simulations to compare (default: 100 500)")
    _pool_options(compute, ex.DEFAULT_SEEDS)
    return parser


def _check_names(parser: argparse.ArgumentParser, kind: str, given: Sequence[str],
                 valid: Sequence[str]) -> None:
    unknown = [name for name in given if name not in valid]
    if unknown:
        plural = "s" if len(unknown) > 1 else ""
        parser.error(f"unknown {kind}{plural} {', '.join(map(repr, unknown))}; "
                     f"valid {kind}s: {', '.join(valid)}")


def _finish(result: RunReport) -> int:
    print(f"{result.completed} episode(s) written, {result.skipped} already present, "
          f"{len(result.failed)} failed, in {result.elapsed_s:.1f} s", file=sys.stderr)
    for key, message in result.failed:
        print(f"  failed {'/'.join(key)}: {message}", file=sys.stderr)
    if result.interrupted:
        return EXIT_INTERRUPTED
    return 0 if result.ok else 1


def _run(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    _check_names(parser, "agent", args.agents, ex.AGENTS)
    _check_names(parser, "map", args.maps, list(ex.all_maps()))
    _check_names(parser, "population", args.populations, list(ex.POPULATIONS))
    specs = ex.episode_specs(args.agents, args.maps, args.seeds, args.populations,
                             n_sims=args.sims, max_steps=args.max_steps,
                             world_model=args.world_model, rollout=args.rollout)
    code = _finish(run_episodes(specs, args.out, workers=args.workers))
    rows = read_rows(args.out)
    if rows:
        print(report.summary_markdown(report.summarise(rows), str(args.out)))
    return code


def _summary(args: argparse.Namespace) -> int:
    rows = _rows(args.csv)
    text = report.summary_markdown(report.summarise(rows), str(args.csv))
    print(text)
    if args.markdown is not None:
        args.markdown.parent.mkdir(parents=True, exist_ok=True)
        args.markdown.write_text(text, encoding="utf-8")
        print(f"wrote {args.markdown}", file=sys.stderr)
    return 0


def _plot(args: argparse.Namespace) -> int:
    for path in report.plot_figures(_rows(args.csv), args.out):
        print(path)
    return 0


def _compute(args: argparse.Namespace) -> int:
    episodes = args.episodes or args.out.with_name(f"{args.out.stem}_episodes.csv")
    specs = ex.compute_specs(args.seeds, args.sims, args.world_model, args.rollout)
    code = _finish(run_episodes(specs, episodes, workers=args.workers))
    # the table covers only this invocation's episodes, even if the file holds more
    wanted = {s.key() for s in specs}
    rows = [r for r in read_rows(episodes) if tuple(r[c] for c in ex.KEY_COLUMNS) in wanted]
    table = report.compute_table(rows)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with args.out.open("w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=report.COMPUTE_COLUMNS)
        writer.writeheader()
        writer.writerows(table)
    print("Mean time per robot decision and mean total reward "
          f"({len(args.seeds)} seed(s) x {len(ex.POPULATIONS[ex.COMPUTE_POPULATION])} "
          "simulated humans per map)\n")
    print(report.compute_markdown(table))
    print(f"wrote {args.out} (episodes in {episodes})", file=sys.stderr)
    return code


def _rows(path: Path) -> list[dict[str, str]]:
    rows = read_rows(path)
    if not rows:
        raise CsvError(f"{path}: no episodes yet")
    return rows


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        if args.command == "run":
            return _run(parser, args)
        if args.command == "summary":
            return _summary(args)
        if args.command == "plot":
            return _plot(args)
        return _compute(args)
    except CsvError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":
    raise SystemExit(main())
