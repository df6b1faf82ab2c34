"""The server measures its capacity at start-up (in a process of its own) and states it; the
``capacity`` and ``validate-config`` commands state it too."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import httpx

from tests.live_server import (
    ROOT,
    copy_study_config,
    free_port,
    start_process,
    stop_process,
    wait_until_healthy,
)


def test_the_server_states_each_studys_capacity_soon_after_start_up(tmp_path: Path) -> None:
    studies = copy_study_config(tmp_path / "studies")
    port = free_port()
    log_path = tmp_path / "server.log"
    with log_path.open("wb") as log:
        process = start_process(tmp_path / "s.db", studies, port, log,
                                env={"STUDY_CAPACITY_CALIBRATION": "startup"})
        try:
            url = f"http://127.0.0.1:{port}"
            wait_until_healthy(url, process, lambda: log_path.read_text(errors="replace"))
            deadline = time.monotonic() + 90
            while True:
                stated = httpx.get(f"{url}/health", timeout=5).json()["capacity"]
                if all(isinstance(v, int) for v in stated.values()) or \
                        time.monotonic() > deadline:
                    break
                time.sleep(0.5)
            # the robots answer in milliseconds, so many can play at once on one worker; the
            # evaluation study's planners cost the most of the shipped studies
            assert all(isinstance(v, int) and v >= 10 for v in stated.values()), stated
            assert stated["evaluation"] <= stated["demo"] <= stated["data_collection"]
            # entry still works while and after measuring
            entry = httpx.post(f"{url}/api/v1/studies/demo/participants",
                               json={"recruitment": {}}, timeout=10)
            assert entry.status_code == 201
        finally:
            stop_process(process)
    assert "capacity: study=evaluation workers=1" in log_path.read_text(errors="replace")


def run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "backend", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=300, check=False)


def test_the_capacity_command_states_the_figure_per_condition() -> None:
    out = run_cli("capacity", "--study", "demo", "--turns", "6", "--workers", "2")
    assert out.returncode == 0, out.stderr
    first, *conditions = out.stdout.splitlines()
    assert first.startswith("study=demo workers=2 deadline_s=1.00 think_time_s=2.0 capacity=")
    assert int(first.rsplit("=", 1)[1]) > 0
    assert {line.split()[0] for line in conditions} == {
        "condition=demo_robot", "condition=practice_robot", "condition=interrupt_explain",
        "condition=bayes_pomcp"}
    unknown = run_cli("capacity", "--study", "nope")
    assert unknown.returncode == 2 and "no study 'nope'" in unknown.stderr
    few = run_cli("capacity", "--turns", "1")
    assert few.returncode == 2 and "--turns must be at least 5" in few.stderr


def test_validate_config_states_the_capacity_unless_told_not_to() -> None:
    out = run_cli("validate-config", "study_config/demo.yaml")
    assert out.returncode == 0, out.stderr
    assert "ok  demo:" in out.stdout and "    capacity: " in out.stdout
    assert "participants at once on 1 decision worker(s) within 1.00 s" in out.stdout
    quiet = run_cli("validate-config", "--no-capacity", "study_config/demo.yaml")
    assert quiet.returncode == 0 and "capacity" not in quiet.stdout
