"""The production path without Docker, for real: scripts/run-production.sh on a fresh
PostgreSQL schema migrates, starts two uvicorn worker processes that both serve requests,
refuses to start with missing settings, and stops cleanly on SIGTERM."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from sqlalchemy import create_engine, inspect

from tests.dbs import database_url
from tests.deploy.sockets import established_sockets, sockets_of
from tests.live_server import free_port

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "run-production.sh"
START_TIMEOUT_S = 90.0
PASSWORD = "a-real-admin-password-for-tests"


@pytest.fixture
def pg_url(tmp_path: Path) -> Iterator[str]:
    yield from database_url("postgresql", tmp_path)


@pytest.fixture(scope="module")
def account_line() -> str:
    """A real STUDY_ADMIN_ACCOUNTS entry, made by the command an experimenter uses."""
    result = subprocess.run([sys.executable, "-m", "backend", "create-admin", "alice",
                             "--password-stdin"], input=PASSWORD + "\n", text=True,
                            capture_output=True, cwd=ROOT, check=True)
    lines = [line for line in result.stdout.splitlines() if line.startswith("alice=scrypt:")]
    assert len(lines) == 1, result.stdout
    return lines[0]


def production_env(tmp_path: Path, url: str, accounts: str, port: int) -> dict[str, str]:
    env = {key: value for key, value in os.environ.items() if not key.startswith("STUDY_")}
    env.update({
        "STUDY_ENV_FILE": str(tmp_path / "no-such.env"),  # only what this test sets
        "STUDY_ENVIRONMENT": "production", "STUDY_DATABASE_URL": url,
        "STUDY_ADMIN_ACCOUNTS": accounts, "STUDY_COOKIE_SECURE": "true",
        "STUDY_HOST": "127.0.0.1", "STUDY_PORT": str(port), "STUDY_WEB_WORKERS": "2",
        "STUDY_PLANNER_WORKERS": "1", "PYTHON": sys.executable})
    return env


def tables(url: str) -> set[str]:
    engine = create_engine(url)
    try:
        return set(inspect(engine).get_table_names())
    finally:
        engine.dispose()


def children(pid: int) -> list[int]:
    found: list[int] = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        text = (task / "children").read_text().split()
        found.extend(int(child) for child in text)
    return found


def cmdline(pid: int) -> str:
    return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()


def wait_healthy(url: str, process: subprocess.Popen[bytes], log: Path) -> None:
    deadline = time.monotonic() + START_TIMEOUT_S
    while time.monotonic() < deadline:
        try:
            if httpx.get(f"{url}/health", timeout=2).status_code == 200:
                return
        except httpx.HTTPError:
            pass
        if process.poll() is not None:
            break
        time.sleep(0.3)
    raise AssertionError(f"the server did not become healthy:\n{log.read_text()}")


def wait_for_log(log: Path, line: bytes, count: int) -> None:
    deadline = time.monotonic() + START_TIMEOUT_S
    while log.read_bytes().count(line) < count:
        assert time.monotonic() < deadline, f"{count} x {line!r} not logged:\n{log.read_text()}"
        time.sleep(0.2)


def test_production_runs_two_workers_that_both_serve_and_stops_cleanly(
        tmp_path: Path, pg_url: str, account_line: str) -> None:
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    log = tmp_path / "server.log"
    with log.open("wb") as out:
        process = subprocess.Popen(["sh", str(SCRIPT)], cwd=tmp_path, stdout=out,
                                   stderr=subprocess.STDOUT,
                                   env=production_env(tmp_path, pg_url, account_line, port))
    clients: list[httpx.Client] = []
    try:
        wait_healthy(url, process, log)
        wait_for_log(log, b"Application startup complete.", 2)
        assert {"studies", "steps", "rounds", "alembic_version"} <= tables(pg_url)
        health = httpx.get(f"{url}/health").json()
        assert health["status"] == "ok" and "demo" in health["studies"]

        # the script exec'd uvicorn: its pid is the supervisor; its workers are the
        # processes the log names
        workers = {int(pid) for pid in re.findall(rb"Started server process \[(\d+)\]",
                                                  log.read_bytes())}
        assert len(workers) == 2, log.read_text()
        assert workers <= set(children(process.pid))
        assert all("multiprocessing" in cmdline(pid) for pid in workers)

        # hold keep-alive connections open until each worker owns at least one of them
        # (every response asserted): both processes accept and answer requests
        serving: set[int] = set()
        for _ in range(60):
            client = httpx.Client(base_url=url, timeout=10)
            clients.append(client)
            assert client.get("/health").status_code == 200
            assert client.get("/").json()["studies"]["demo"] == "/study/demo"
            connections = established_sockets(port)
            serving = {pid for pid in workers if sockets_of(pid) & connections}
            if serving == workers:
                break
        assert serving == workers, f"only {serving} of {workers} served {len(clients)} clients"

        # the account line signs in (production cookie: Secure), a wrong password does not
        signed = httpx.post(f"{url}/admin/login", follow_redirects=False,
                            data={"username": "alice", "password": PASSWORD})
        assert signed.status_code == 303, signed.text
        assert "secure" in signed.headers["set-cookie"].lower()
        wrong = httpx.post(f"{url}/admin/login", data={"username": "alice", "password": "no"})
        assert wrong.status_code == 401
    finally:
        for client in clients:
            client.close()
        process.send_signal(signal.SIGTERM)
        try:
            code = process.wait(timeout=30)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
            raise
    assert code == 0, log.read_text()
    text = log.read_text()
    for pid in workers:
        assert f"Finished server process [{pid}]" in text
        assert not Path(f"/proc/{pid}").exists()


@pytest.mark.parametrize(("change", "named"), [
    ({"STUDY_ADMIN_ACCOUNTS": ""}, "STUDY_ADMIN_ACCOUNTS is empty"),
    ({"STUDY_ENVIRONMENT": "development"}, "STUDY_ENVIRONMENT must be 'production'"),
    ({"STUDY_COOKIE_SECURE": "false"}, "STUDY_COOKIE_SECURE must be true"),
    ({"STUDY_DATABASE_URL": ""}, "STUDY_DATABASE_URL is not set"),
    ({"STUDY_WEB_WORKERS": "0"}, "STUDY_WEB_WORKERS must be a whole number"),
])
def test_the_script_refuses_to_start_and_touches_nothing(
        tmp_path: Path, pg_url: str, account_line: str, change: dict[str, str],
        named: str) -> None:
    env = {**production_env(tmp_path, pg_url, account_line, free_port()), **change}
    result = subprocess.run(["sh", str(SCRIPT)], cwd=tmp_path, env=env, capture_output=True,
                            text=True, timeout=60)
    assert result.returncode == 2
    assert "refusing to start" in result.stderr and named in result.stderr, result.stderr
    assert tables(pg_url) == set(), "a refused start must not migrate"


def test_the_script_runs_the_servers_own_checks_before_migrating(
        tmp_path: Path, pg_url: str) -> None:
    """An account line that is present but unusable is caught before any worker starts."""
    env = production_env(tmp_path, pg_url, "alice=not-a-hash", free_port())
    result = subprocess.run(["sh", str(SCRIPT)], cwd=tmp_path, env=env, capture_output=True,
                            text=True, timeout=90)
    assert result.returncode == 2, result.stdout + result.stderr
    assert "alice" in result.stderr and "refusing to start" in result.stderr, result.stderr
    assert tables(pg_url) == set()


def test_the_server_itself_refuses_production_without_accounts(
        tmp_path: Path, pg_url: str) -> None:
    """Behind the script's check, the application refuses too (e.g. a hand-made command)."""
    env = production_env(tmp_path, pg_url, "", free_port())
    result = subprocess.run(
        [sys.executable, "-m", "backend", "serve", "--port", env["STUDY_PORT"]],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=90)
    assert result.returncode != 0
    assert "refusing to start in production" in result.stderr + result.stdout
    assert "STUDY_ADMIN_ACCOUNTS is empty" in result.stderr + result.stdout
