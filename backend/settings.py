"""Server settings, read from the environment (prefix ``STUDY_``) or a ``.env`` file.

Every setting has a development default so ``make run`` needs nothing; production sets at least
``STUDY_DATABASE_URL`` (PostgreSQL: ``postgresql+psycopg://user@host/db``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

ROOT = Path(__file__).resolve().parent.parent


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="STUDY_", env_file=".env", extra="ignore")

    database_url: str = f"sqlite:///{ROOT / 'data' / 'study.db'}"
    study_dir: Path = ROOT / "study_config"
    default_study: str = "demo"
    # unpublished map files outside the repository; backend.map_library reads the same
    # variable itself (map loading also runs where no Settings exist: workers, the CLI)
    maps_dir: Path | None = None

    @field_validator("maps_dir", mode="before")
    @classmethod
    def _empty_is_none(cls, value: object) -> object:
        # `STUDY_MAPS_DIR=` (as in .env.example) means no private folder, not the current one
        return None if isinstance(value, str) and not value.strip() else value
    # planner decisions run in this many worker processes (0: in a thread of this process,
    # which tests use to stay fast; production keeps >= 1 so searches never share the GIL
    # with request handling)
    planner_workers: int = Field(default=1, ge=0, le=64)
    # threads per web worker for database work (Starlette's default is 40); requests wait for
    # one, never while holding a write lock, so any number of participants can share a few
    web_threads: int = Field(default=40, ge=2, le=1000)
    # a decision that has not come back this long after its own time bound is abandoned and
    # the fallback policy answers instead
    decision_grace_s: float = Field(default=2.0, gt=0)
    # a decision waits at most this long for a free worker (every worker busy: the fallback
    # answers, and the step says so); its own deadline starts once a worker has it
    decision_queue_s: float = Field(default=10.0, gt=0)
    # who answers when a decision worker dies, overruns or stays busy: no assistance, or the
    # heuristic robot (STUDY_DECISION_FALLBACK)
    decision_fallback: Literal["no_assist", "heuristic"] = "no_assist"
    # time every study's robots at start-up (in a separate process) and state how many
    # participants can play at once (backend/study/decisions/capacity.py); "off": no
    # measurement, and only a study's fixed capacity.max_concurrent limits entry
    capacity_calibration: Literal["startup", "off"] = "startup"
    # with decisions on Celery: how often the server looks for decision workers that joined
    # or left, measures the new ones and restates each study's capacity
    capacity_refresh_s: float = Field(default=30.0, gt=0)
    # CPU of the web process per move (request, database write, reply): bounds the stated
    # capacity when the robots are cheap. bench/load.py prints it as web_ms_per_move: 7-10 ms
    # on the 2-core development machine with SQLite, the higher figure with Celery
    web_ms_per_move: float = Field(default=10.0, gt=0)
    # where robot decisions run: "pool" (worker processes of this server, the default; no
    # broker needed) or "celery" (tasks on the broker below, computed by `python -m backend
    # decision-worker` processes on any machine: backend/study/decisions/celery_engine.py)
    decision_engine: Literal["pool", "celery"] = "pool"
    celery_broker_url: str = "redis://127.0.0.1:6379/0"
    celery_result_url: str | None = None  # default: the broker (Redis)
    # how often the server applies the studies' timeouts by itself (idle participants and
    # unconsented entries end when they fall due, not only when the next person arrives)
    timeout_sweep_s: float = Field(default=60.0, gt=0, le=3600)
    cookie_secure: bool = False
    cookie_name: str = "study_session"
    echo_sql: bool = False
    # request bodies above this many bytes are refused with 413 before any route runs (the
    # largest real one, a questionnaire with free-text answers, is a few KiB)
    max_body_bytes: int = Field(default=64 * 1024, ge=1024, le=16 * 1024 * 1024)
    # production refuses to start without real admin accounts and Secure cookies
    # (backend/study/administration/accounts.py::resolve_accounts); development has a
    # documented dev account
    environment: Literal["development", "production"] = "development"
    # experimenter accounts, ``alice=<hash>;bob=<hash>``; each entry comes from
    # ``python -m backend create-admin alice``
    admin_accounts: str = ""
    admin_cookie_name: str = "study_admin"
    # a session ends after this long without a request, and in any case after the maximum
    admin_session_hours: float = Field(default=8.0, gt=0, le=24 * 7)
    admin_session_max_hours: float = Field(default=24.0, gt=0, le=24 * 30)
    # wrong passwords allowed per username and client address within the window
    admin_login_max_failures: int = Field(default=5, ge=1, le=1000)
    admin_login_window_minutes: int = Field(default=15, ge=1, le=24 * 60)
    # wrong passwords allowed per client address whatever the usernames, and from everywhere
    # together, within the same window: a flood of guesses meets a 429 (docs/admin.md)
    admin_login_address_max_failures: int = Field(default=20, ge=1, le=100_000)
    admin_login_global_max_failures: int = Field(default=100, ge=1, le=1_000_000)
    # password hashes (scrypt, ~0.1 s of CPU and 32 MiB each) run at once per web worker; a
    # sign-in finding none free waits this long, then gets 503 with Retry-After, unhashed
    admin_login_hashing_slots: int = Field(default=2, ge=1, le=64)
    admin_login_hashing_wait_s: float = Field(default=2.0, ge=0.01, le=60)
    # a sign-in refused by the limits is answered after this long (holding nothing): a client
    # that waits for each answer before the next try cannot keep the server busy with 429s
    admin_login_refusal_hold_s: float = Field(default=1.0, ge=0, le=30)
    # page events kept per participant (count, and bytes of kind, page and detail together)
    # and the size of one event: beyond them 429 (413 for one event), and nothing is stored
    event_max_count: int = Field(default=2000, ge=1, le=1_000_000)
    event_max_total_bytes: int = Field(default=1_000_000, ge=1024, le=1024 * 1024 * 1024)
    event_max_bytes: int = Field(default=4096, ge=256, le=1024 * 1024)
    # where the server is reached, only for the development admin notice printed at start
    server_url: str = "http://127.0.0.1:8000"


def get_settings() -> Settings:
    return Settings()
