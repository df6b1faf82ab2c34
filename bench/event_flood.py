"""Event flood: what one participant sending page events as fast as it can costs the database.

Usage: python bench/event_flood.py [--events N] [--kib K]

The attack of issue 19: one participant posts ``N`` events (default 1,025) whose detail is ``K``
KiB of text (default 60), then the same number of small ones, through the real app on a fresh
SQLite file. Before the caps the database grew 74 MB in 5 s. Prints the answers by status
code, the events stored and how much the database file grew:

  phase=<large|small> sent=<n> status_<code>=<n> ... stored=<n> db_growth_kib=<f> seconds=<f>
"""

from __future__ import annotations

import argparse
import collections
import tempfile
import time
from pathlib import Path

from fastapi.testclient import TestClient
from sqlalchemy import create_engine, func, select

from backend.api.app import create_app
from backend.db.models import Event
from backend.settings import Settings


def db_size(folder: Path) -> int:
    return sum(p.stat().st_size for p in folder.glob("study.db*"))


def stored(url: str) -> int:
    engine = create_engine(url)
    try:
        with engine.connect() as connection:
            return int(connection.scalar(select(func.count()).select_from(Event)) or 0)
    finally:
        engine.dispose()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--events", type=int, default=1025)
    parser.add_argument("--kib", type=int, default=60)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        url = f"sqlite:///{folder / 'study.db'}"
        with TestClient(create_app(Settings(database_url=url, planner_workers=0))) as client:
            entry = client.post("/api/v1/studies/demo/participants", json={"recruitment": {}})
            headers = {"Authorization": f"Bearer {entry.json()['token']}"}
            for phase, padding in (("large", args.kib * 1024), ("small", 10)):
                before, started = db_size(folder), time.perf_counter()
                codes: collections.Counter[int] = collections.Counter()
                body = {"kind": "focus_lost", "page": "consent", "detail": {"note": "x" * padding}}
                for _ in range(args.events if phase == "large" else 3000):
                    codes[client.post("/api/v1/me/events", json=body, headers=headers)
                          .status_code] += 1
                seconds = time.perf_counter() - started
                growth = (db_size(folder) - before) / 1024
                answers = " ".join(f"status_{code}={n}" for code, n in sorted(codes.items()))
                print(f"phase={phase} sent={sum(codes.values())} {answers} stored={stored(url)} "
                      f"db_growth_kib={growth:.1f} seconds={seconds:.1f}", flush=True)


if __name__ == "__main__":
    main()
