"""A private Redis broker and Celery decision workers, for the tests and ``bench/load.py``.

Each is a real process: ``redis-server`` on a port of its own (so a test may stop and
restart it without touching the machine's Redis), and ``python -m backend decision-worker``
in a session of its own (so ``stop_worker`` kills it with the processes it forked).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from tests.live_server import ROOT


def start_redis(port: int, folder: Path) -> subprocess.Popen[bytes]:
    process = subprocess.Popen(
        ["redis-server", "--port", str(port), "--bind", "127.0.0.1", "--save", "",
         "--appendonly", "no", "--dir", str(folder)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        if subprocess.run(["redis-cli", "-p", str(port), "ping"], capture_output=True,
                          text=True, check=False).stdout.strip() == "PONG":
            return process
        time.sleep(0.1)
    process.kill()
    raise RuntimeError("redis-server did not start")


def start_worker(broker: str, log: Path, *, concurrency: int = 1) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        [sys.executable, "-m", "backend", "decision-worker", "--concurrency", str(concurrency),
         "--broker", broker], cwd=ROOT, stdout=log.open("ab"), stderr=subprocess.STDOUT,
        start_new_session=True, env={**os.environ, "PYTHONPATH": str(ROOT)})


def stop_worker(process: subprocess.Popen[bytes]) -> None:
    """Kill the worker and the decision processes it forked (its whole session)."""
    if process.poll() is None:
        os.killpg(process.pid, signal.SIGKILL)
    process.wait(timeout=10)
