"""Pilot a study with simulated participants: ``python -m backend.bots --study demo --n 20``.

Each bot enters the study through the real participant API (flagged as a bot), consents,
answers every questionnaire with valid random answers, plays every round with a simulated
human model (its moves come from the model, given only what a participant sees), ranks the
robots at random and completes. The summary goes to stdout, the progress line to stderr.
Exit status: 0 when every bot completed, 1 when any failed, 2 for bad arguments.
"""

from __future__ import annotations

import argparse
import json
import os
import secrets
import sys
from collections.abc import Sequence
from pathlib import Path

from backend.bots.conditions import study_condition_ids
from backend.bots.runner import RunSettings, run_bots
from backend.bots.summary import render, summarise
from backend.humans.population import HumanFactory, parse_population
from backend.settings import Settings

EXAMPLES = """examples:
  python -m backend.bots --study demo --n 20 \\
      --population "static:psi=0.7,theta=beta(60,40)" --url http://127.0.0.1:8000
  python -m backend.bots --study demo --n 40 --seed 7 --json \\
      --population "static:psi=0.9,theta=beta(80,20);dynamic:rule=outcome"

Without --seed a fresh seed is drawn and printed in the summary, so runs against the same
database never collide (the recruitment ids are bot-<seed>-<i>, and a study that refuses repeat
participation would refuse a second run with the same seed); pass it back to repeat a run.
"""
DEFAULT_POPULATION = "static:psi=0.7,theta=beta(60,40)"


def _population(text: str) -> list[HumanFactory]:
    try:
        return parse_population(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _positive(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}") from None
    if not 0 < value <= 3600:
        raise argparse.ArgumentTypeError(f"must be between 0 and 3600 seconds, got {text}")
    return value


def _url(text: str) -> str:
    if not text.startswith(("http://", "https://")):
        raise argparse.ArgumentTypeError(f"expected an http:// or https:// address, got {text!r}")
    return text.rstrip("/")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m backend.bots", description=__doc__, epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--study", default="demo", help="study slug (default: %(default)s)")
    parser.add_argument("--n", type=_positive, default=1,
                        help="participants to play (default: %(default)s)")
    parser.add_argument("--population", type=_population, default=DEFAULT_POPULATION,
                        metavar="SPECS",
                        help="simulated humans, e.g. 'static:psi=0.7,theta=beta(60,40)'; "
                             "several specs separated by ';' are used in turn (bot i plays "
                             "spec i mod k) and summarised apart (default: %(default)s)")
    parser.add_argument("--url", type=_url, default="http://127.0.0.1:8000",
                        help="the study server (default: %(default)s)")
    parser.add_argument("--concurrency", type=_positive,
                        help="bots playing at the same time (default: min(n, 8))")
    parser.add_argument("--seed", type=int, default=None,
                        help="seeds every bot's answers and moves; also names the bots "
                             "(bot-<seed>-<i>) (default: a fresh seed, printed)")
    parser.add_argument("--timeout", type=_seconds, default=30.0, metavar="SECONDS",
                        help="per-request timeout (default: %(default)s)")
    parser.add_argument("--retry-for", type=_seconds, default=None, metavar="SECONDS",
                        help="keep retrying a failed request (network error or 5xx, same "
                             "body) for this long, e.g. while the server restarts (default: "
                             "3 retries over about 2 s)")
    parser.add_argument("--arrive-over", type=_seconds, default=0.0, metavar="SECONDS",
                        help="spread the bots' arrivals evenly over this long, as a real "
                             "study's participants trickle in (default: all at once)")
    parser.add_argument("--key", default=os.environ.get("STUDY_BOT_KEY"), metavar="KEY",
                        help="the study's bot link key (admin site: Pilot and bot links, or "
                             "python -m backend entry-key --study S --kind bot); default: "
                             "STUDY_BOT_KEY. Without one the server would count the bots as "
                             "real participants, so none is refused")
    parser.add_argument("--study-dir", type=Path, default=None, metavar="DIR",
                        help="the study files that name the robots' condition ids in the "
                             "summary (the participant API shows only their labels; default: "
                             "the server's STUDY_STUDY_DIR, else study_config/)")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.add_argument("--quiet", action="store_true", help="no progress line on stderr")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help (0) or a usage error (2): report, do not exit
        return exc.code if isinstance(exc.code, int) else 2
    if not args.key:
        print("python -m backend.bots: a bot link key is needed (--key or STUDY_BOT_KEY): make "
              f"one with `python -m backend entry-key --study {args.study} --kind bot` or on "
              "the admin site's Pilot and bot links page", file=sys.stderr)
        return 2
    populations: list[HumanFactory] = args.population  # argparse parses the default too
    concurrency = args.concurrency or min(args.n, 8)
    if args.seed is None:
        args.seed = secrets.randbelow(1_000_000)
    settings = RunSettings(url=args.url, study=args.study, n=args.n, populations=populations,
                           seed=args.seed, concurrency=concurrency, timeout_s=args.timeout,
                           retry_for_s=args.retry_for or 0.0, arrive_over_s=args.arrive_over,
                           entry_key=args.key)
    results = run_bots(settings, progress=None if args.quiet else sys.stderr)
    study_dir = args.study_dir or Settings().study_dir
    summary = summarise(results, study=args.study, url=args.url, seed=args.seed,
                        concurrency=concurrency,
                        condition_ids=study_condition_ids(study_dir, args.study))
    print(json.dumps(summary, indent=2) if args.json else render(summary))
    return 0 if summary["failed"] == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
