"""Real-browser tests: Debian's Chromium driven by Playwright against the real server
(uvicorn on a free loopback port with a fresh SQLite file). Screenshots of every page type go
to ``artifacts/screenshots/``."""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

CHROMIUM = "/usr/bin/chromium"
ROOT = Path(__file__).resolve().parents[2]
SHOTS = ROOT / "artifacts" / "screenshots"
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                 "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run"]


@pytest.fixture(scope="session")
def browser_type_launch_args() -> dict[str, Any]:
    # never `playwright install`: the browser is Debian's
    if not Path(CHROMIUM).exists():
        pytest.fail(f"{CHROMIUM} is missing: install Debian's chromium (.ci/run does)")
    return {"executable_path": CHROMIUM, "args": CHROMIUM_ARGS, "headless": True}


@pytest.fixture(scope="session")
def browser_context_args() -> dict[str, Any]:
    return {"viewport": {"width": 1280, "height": 800}}


# A test-only study: both heuristic explanation styles (so the tests see an interruption and
# a take-control), no demo or practice round, and a redirect back to this server.
BROWSER_CHECK = """
slug: browser_check
title: "Browser check"
description: "Two short rounds with two robots."
estimated_minutes: 5
recruitment: {params: [PROLIFIC_PID], participant_id_param: null}
completion: {code: "BROWSER1", redirect_url: "{base}/health?cc={completion_code}"}
consent: {text: "A test study."}
rules: {max_steps: 50, sensor_limit: 3}
conditions:
  - {id: interrupting, label: "Robot A", policy: heuristic, style: interrupt_explain}
  - {id: taking_over, label: "Robot B", policy: heuristic, style: take_control_explain}
rounds_per_condition: 1
counterbalance: latin_square
maps: {pool: [SMALL3, SMALL4], assignment: fixed}
questionnaires: {post_round: [trust], post_study_ranking: true}
"""


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


class LiveServer:
    def __init__(self, url: str, database: Path, process: subprocess.Popen[bytes]) -> None:
        self.url = url
        self.database = database
        self.process = process


@pytest.fixture(scope="module")
def live_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    folder = tmp_path_factory.mktemp("server")
    database = folder / "study.db"
    port = _free_port()
    studies = folder / "studies"
    shutil.copytree(ROOT / "study_config", studies)
    (studies / "browser_check.yaml").write_text(
        BROWSER_CHECK.replace("{base}", f"http://127.0.0.1:{port}"))
    env = {**os.environ, "STUDY_DATABASE_URL": f"sqlite:///{database}",
           "STUDY_PLANNER_WORKERS": "1", "STUDY_STUDY_DIR": str(studies)}
    log = (folder / "server.log").open("wb")
    process = subprocess.Popen(
        [sys.executable, "-m", "backend", "serve", "--host", "127.0.0.1", "--port", str(port)],
        cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT)
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 60
    while True:
        try:
            if httpx.get(f"{url}/health", timeout=1).status_code == 200:
                break
        except httpx.HTTPError:
            pass
        if process.poll() is not None or time.monotonic() > deadline:
            process.kill()
            raise RuntimeError(f"the server did not start: {(folder / 'server.log').read_text()}")
        time.sleep(0.2)
    try:
        yield LiveServer(url, database, process)
    finally:
        process.terminate()
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
        log.close()


@pytest.fixture(scope="session")
def shots() -> Path:
    SHOTS.mkdir(parents=True, exist_ok=True)
    return SHOTS
