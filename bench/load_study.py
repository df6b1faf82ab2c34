"""``bench/load.py --study SLUG``: load on a study the server ships, at its stated capacity.

See ``bench/load.py``'s docstring for the options and the output; this module holds the part
that serves a copy of ``study_config/``, reads the capacity the server states and measures the
response time per condition from the database afterwards.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import threading
import time
from pathlib import Path

import httpx
import yaml
from load import (
    POPULATION,
    ROOT,
    Moves,
    RunSettings,
    database,
    parse_population,
    percentile,
    run_bots,
    server,
)


def stated_capacity(url: str, slug: str, timeout_s: float = 180.0) -> int:
    """What the server says it can serve, once its start-up measurement is done."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = httpx.get(f"{url}/health", timeout=5).json()["capacity"].get(slug)
        if isinstance(value, int):
            return value
        time.sleep(0.5)
    raise SystemExit(f"the server did not state a capacity for {slug!r} in {timeout_s:.0f} s")


def condition_times(url: str, slug: str) -> dict[str, tuple[list[float], int]]:
    """Per condition: each turn's wait (move received to answer written, ms) and fallbacks."""
    from sqlalchemy import create_engine, select
    from sqlalchemy.orm import Session

    from backend.db.models import Participant, Round, Step

    engine = create_engine(url)
    out: dict[str, tuple[list[float], int]] = {}
    with Session(engine) as session:
        rows = session.execute(
            select(Round.condition_id, Step.received_at, Step.decided_at, Step.fallback)
            .join(Round, Step.round_id == Round.id)
            .join(Participant, Round.participant_id == Participant.id)
            .where(Participant.study_slug == slug)).all()
    engine.dispose()
    for condition, received, decided, fallback in rows:
        waits, fallbacks = out.setdefault(condition, ([], 0))
        waits.append((decided - received).total_seconds() * 1000)
        out[condition] = (waits, fallbacks + (fallback is not None))
    return out


def run_shipped(args: argparse.Namespace) -> str:
    port, slug = args.port, args.study
    with tempfile.TemporaryDirectory(prefix="load-") as tmp:
        folder = Path(tmp)
        studies = folder / "studies"
        shutil.copytree(ROOT / "study_config", studies)
        path = studies / f"{slug}.yaml"
        if not path.exists():
            raise SystemExit(f"no study {slug!r} in study_config/")
        # the demo and practice rounds' robots cost nothing: left out, the bots reach the
        # main rounds' robots (what the capacity is for) within the first minute
        data = yaml.safe_load(path.read_text())
        data.pop("demo", None)
        data.pop("practice", None)
        data["max_participants"] = None  # a recruitment cap would turn the bots away first
        path.write_text(yaml.safe_dump(data, sort_keys=False))
        with database(args.database, folder) as url, \
                server(url, studies, folder, port, args.workers, args.planner_workers,
                       study=slug, calibrate=True):
            base = f"http://127.0.0.1:{port}"
            capacity = stated_capacity(base, slug)
            n = args.participants if args.times_capacity is None else max(
                1, round(args.times_capacity * capacity))
            moves = Moves(args.think_ms / 1000, args.seed)
            settings = RunSettings(url=base, study=slug, n=n,
                                   populations=parse_population(POPULATION), seed=args.seed,
                                   concurrency=n, timeout_s=60.0, on_request=moves.record,
                                   arrive_over_s=args.arrive_over)
            stop = threading.Event()
            timer = threading.Timer(args.duration_s, stop.set)
            timer.start()
            started = time.monotonic()
            results = run_bots(settings, stop=stop)
            timer.cancel()
            elapsed = time.monotonic() - started
            per_condition = condition_times(url, slug)
            if args.server_log:
                shutil.copyfile(folder / "server.log", args.server_log)
    deadline_ms = 1000 * _deadline(slug)
    admitted = sum(r.participant_code is not None for r in results)
    waited = sum(r.entry_wait_s > 0 or r.participant_code is None for r in results)
    errors = sum(r.failure is not None and r.failure.kind != "bot interrupted"
                 for r in results)
    fallbacks = sum(f for _, f in per_condition.values())
    for failure in {r.failure for r in results if r.failure is not None
                    and r.failure.kind != "bot interrupted"}:
        print(f"error: {failure.kind}: {failure.message}", file=sys.stderr)
    lat = moves.latencies_ms
    lines = [f"study={slug} participants={n} stated_capacity={capacity} admitted={admitted} "
             f"waited={waited} database={args.database} planner_workers={args.planner_workers} "
             f"think_ms={args.think_ms} arrive_over_s={args.arrive_over:g} "
             f"seconds={elapsed:.1f} moves={len(lat)} errors={errors} fallbacks={fallbacks} "
             f"deadline_ms={deadline_ms:.0f} client_p50_ms={percentile(lat, 50):.1f} "
             f"client_p95_ms={percentile(lat, 95):.1f}"]
    worst = 0.0
    for condition, (waits, falls) in sorted(per_condition.items()):
        worst = max(worst, percentile(waits, 95))
        lines.append(f"condition={condition} moves={len(waits)} "
                     f"p50_ms={percentile(waits, 50):.1f} p95_ms={percentile(waits, 95):.1f} "
                     f"max_ms={max(waits):.1f} fallbacks={falls}")
    need = deadline_ms + 250
    lines.append(f"target=p95_within_deadline value={worst:.1f} need<={need:.0f} "
                 f"met={'yes' if worst <= need else 'no'}")
    lines.append(f"target=no_fallbacks value={fallbacks} need=0 "
                 f"met={'yes' if fallbacks == 0 else 'no'}")
    if n > capacity:
        lines.append(f"target=newcomers_wait value={waited} need>={n - capacity} "
                     f"met={'yes' if waited >= n - capacity else 'no'}")
    return "\n".join(lines)


def _deadline(slug: str) -> float:
    from backend.study.capacity import deadline_of
    from backend.study.config import load_study

    return deadline_of(load_study(ROOT / "study_config" / f"{slug}.yaml"))
