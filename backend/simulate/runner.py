"""Run episodes in a process pool and append one CSV row per finished episode.

Resumable: episodes whose key (``experiments.KEY_COLUMNS``) is already in the CSV are skipped,
so an interrupted or extended run (more seeds, more agents) only plays what is missing. Each
row is flushed as soon as its episode finishes, so a crash loses at most the running episodes.
"""

from __future__ import annotations

import csv
import signal
import sys
import time
import traceback
from collections.abc import Sequence
from concurrent.futures import (
    FIRST_COMPLETED,
    Future,
    ProcessPoolExecutor,
    as_completed,
    wait,
)
from dataclasses import dataclass, field
from pathlib import Path
from typing import TextIO

from backend.simulate.experiments import COLUMNS, KEY_COLUMNS, EpisodeSpec, Key, play_episode


class CsvError(Exception):
    """The results file cannot be resumed (unreadable, or written with other columns)."""


@dataclass
class RunReport:
    requested: int
    skipped: int
    completed: int = 0
    failed: list[tuple[Key, str]] = field(default_factory=list)
    interrupted: bool = False
    elapsed_s: float = 0.0

    @property
    def ok(self) -> bool:
        return not self.failed and not self.interrupted


def read_rows(path: Path) -> list[dict[str, str]]:
    """The rows of a results CSV; raises CsvError naming the problem."""
    try:
        with path.open(newline="", encoding="utf-8") as fh:
            reader = csv.DictReader(fh)
            header = tuple(reader.fieldnames or ())
            rows = list(reader)
    except FileNotFoundError:
        raise CsvError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise CsvError(f"{path}: cannot read: {exc}") from None
    missing = [c for c in KEY_COLUMNS if c not in header]
    if missing:
        raise CsvError(f"{path}: not a simulation results file (missing {', '.join(missing)})")
    return rows


def done_keys(path: Path) -> set[Key]:
    """Keys of the episodes already in ``path`` (empty if it does not exist yet)."""
    if not path.exists() or path.stat().st_size == 0:
        return set()
    _drop_partial_line(path)
    with path.open(newline="", encoding="utf-8") as fh:
        header = tuple(next(csv.reader(fh), ()))
    if header != COLUMNS:
        raise CsvError(f"{path} was written with other columns; resume needs exactly "
                       f"{','.join(COLUMNS)}. Write to a new --out file instead.")
    return {tuple(row[c] for c in KEY_COLUMNS) for row in read_rows(path)}


def _drop_partial_line(path: Path) -> None:
    # a process killed mid-write leaves a line without its newline: drop it, it will rerun
    data = path.read_bytes()
    if data.endswith(b"\n"):
        return
    keep = data.rfind(b"\n") + 1
    with path.open("r+b") as fh:
        fh.truncate(keep)
    print(f"warning: {path}: dropped an incomplete last line", file=sys.stderr)


class Progress:
    """One status line: done/total, episodes per second and ETA. Rewritten in place on a
    terminal; on a log file (not a tty) printed at most every ``log_every_s`` seconds."""

    def __init__(self, total: int, stream: TextIO | None, *, log_every_s: float = 15.0) -> None:
        self.total = total
        self.stream = stream
        self.tty = bool(stream is not None and stream.isatty())
        self.every = 0.25 if self.tty else log_every_s
        self.started = time.monotonic()
        self.last = -float("inf")
        self.done = 0
        self.failed = 0

    def advance(self, *, failed: bool = False) -> None:
        self.done += 1
        self.failed += failed
        now = time.monotonic()
        if now - self.last >= self.every or self.done == self.total:
            self.last = now
            self.show(now)

    def show(self, now: float) -> None:
        if self.stream is None:
            return
        elapsed = max(now - self.started, 1e-9)
        rate = self.done / elapsed
        left = (self.total - self.done) / rate if rate > 0 else float("inf")
        line = (f"{self.done}/{self.total} episodes  {rate:.2f} ep/s  "
                f"elapsed {_clock(elapsed)}  ETA {_clock(left)}")
        if self.failed:
            line += f"  ({self.failed} failed)"
        end = "\n" if not self.tty or self.done == self.total else ""
        self.stream.write(("\r" + line.ljust(78)) if self.tty else line)
        self.stream.write(end)
        self.stream.flush()

    def note(self, text: str) -> None:
        if self.stream is not None:
            self.stream.write(("\n" if self.tty and self.done < self.total else "") + text + "\n")
            self.stream.flush()


def _clock(seconds: float) -> str:
    if seconds == float("inf"):
        return "--:--"
    minutes, secs = divmod(round(seconds), 60)
    hours, minutes = divmod(minutes, 60)
    return f"{hours}:{minutes:02d}:{secs:02d}" if hours else f"{minutes:02d}:{secs:02d}"


def _ignore_sigint() -> None:
    # Ctrl-C reaches the whole process group; only the parent should react to it
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def run_episodes(
    specs: Sequence[EpisodeSpec],
    out: Path,
    *,
    workers: int,
    progress: bool = True,
) -> RunReport:
    """Play every spec whose key is not yet in ``out`` and append its row to ``out``.

    Ctrl-C stops submitting work, waits for the episodes already running and writes them.
    A failing episode is reported (with its traceback) and the others go on.
    """
    if workers < 1:
        raise ValueError("workers must be at least 1")
    started = time.monotonic()
    done = done_keys(out)
    pending = [s for s in specs if s.key() not in done]
    report = RunReport(requested=len(specs), skipped=len(specs) - len(pending))
    bar = Progress(len(pending), sys.stderr if progress else None)  # looked up per call
    bar.note(f"{len(specs)} episodes: {report.skipped} already in {out}, "
             f"{len(pending)} to run on {workers} worker(s)")
    out.parent.mkdir(parents=True, exist_ok=True)
    fresh = not out.exists() or out.stat().st_size == 0
    with out.open("a", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=COLUMNS)
        if fresh:
            writer.writeheader()
            fh.flush()
        if pending:
            _run_pool(pending, workers, writer, fh, report, bar)
    report.elapsed_s = time.monotonic() - started
    return report


def _run_pool(pending: list[EpisodeSpec], workers: int, writer: csv.DictWriter[str],
              fh: TextIO, report: RunReport, bar: Progress) -> None:
    # Only ``workers`` episodes are in flight at a time, so Ctrl-C waits for those alone
    # (an executor's queued calls cannot be cancelled once handed to a worker).
    queue = iter(pending)
    inflight: dict[Future[dict[str, str]], EpisodeSpec] = {}

    def handle(future: Future[dict[str, str]]) -> None:
        spec = inflight.pop(future)
        try:
            row = future.result()
        except Exception as exc:  # report and keep going: hours of work are at stake
            report.failed.append((spec.key(), f"{type(exc).__name__}: {exc}"))
            bar.note(f"episode failed: {'/'.join(spec.key())}\n"
                     + "".join(traceback.format_exception(exc)).rstrip())
            bar.advance(failed=True)
            return
        writer.writerow(row)
        fh.flush()
        report.completed += 1
        bar.advance()

    with ProcessPoolExecutor(max_workers=min(workers, len(pending)),
                             initializer=_ignore_sigint) as pool:

        def submit_next() -> None:
            spec = next(queue, None)
            if spec is not None:
                inflight[pool.submit(play_episode, spec)] = spec

        try:
            for _ in range(workers):
                submit_next()
            while inflight:
                finished, _ = wait(inflight, return_when=FIRST_COMPLETED)
                for future in finished:
                    handle(future)
                    submit_next()
        except KeyboardInterrupt:
            report.interrupted = True
            bar.note(f"interrupted: finishing {len(inflight)} running episode(s); "
                     "rerun the same command to resume")
            for future in as_completed(list(inflight)):
                handle(future)
