"""Engines and sessions for SQLite (default) and PostgreSQL (psycopg 3), and schema migration.

SQLite gets WAL (readers never block the writer), foreign keys on, and a busy timeout so a
second writer waits instead of failing. Within one process, writers also queue on a lock of
ours (``WriteGate``) instead of SQLite's busy handler, which polls with sleeps of up to 100 ms
and serves whoever polls first: under a burst of writes (a hundred participants joining at
once) some would wait past the timeout while others went round twice.

``migrate`` runs ``alembic upgrade head``: the schema always comes from the migrations, in tests
too.
"""

from __future__ import annotations

import sqlite3
import threading
from pathlib import Path
from typing import Any

from sqlalchemy import Engine, create_engine, event
from sqlalchemy.engine import make_url
from sqlalchemy.exc import OperationalError
from sqlalchemy.orm import Session, sessionmaker

ROOT = Path(__file__).resolve().parent.parent.parent
SQLITE_BUSY_TIMEOUT_MS = 10_000


def normalise_url(url: str) -> str:
    """Accept the usual ``postgresql://`` / ``postgres://`` spellings and use psycopg 3."""
    for prefix in ("postgres://", "postgresql://"):
        if url.startswith(prefix):
            return "postgresql+psycopg://" + url[len(prefix):]
    return url


def make_engine(url: str, *, echo: bool = False) -> Engine:
    url = normalise_url(url)
    parsed = make_url(url)
    if parsed.get_backend_name() == "sqlite":
        database = parsed.database
        if database and database != ":memory:":
            Path(database).parent.mkdir(parents=True, exist_ok=True)
        connect = {"timeout": SQLITE_BUSY_TIMEOUT_MS / 1000, "check_same_thread": False}
        # one kept connection per web thread (40 by default): no reconnecting under load
        engine = create_engine(url, echo=echo, connect_args=connect, pool_size=40,
                               max_overflow=20)
        event.listen(engine, "connect", _sqlite_pragmas)
        WriteGate(SQLITE_BUSY_TIMEOUT_MS / 1000).install(engine)
        return engine
    return create_engine(url, echo=echo, pool_pre_ping=True, pool_size=10, max_overflow=20)


def _sqlite_pragmas(dbapi_connection: Any, _record: Any) -> None:
    cursor = dbapi_connection.cursor()
    cursor.execute("PRAGMA journal_mode=WAL")
    cursor.execute("PRAGMA foreign_keys=ON")
    cursor.execute(f"PRAGMA busy_timeout={SQLITE_BUSY_TIMEOUT_MS}")
    cursor.execute("PRAGMA synchronous=NORMAL")  # safe with WAL; a crash loses no commit
    cursor.close()


WRITES = ("INSERT", "UPDATE", "DELETE", "REPLACE")


class WriteGate:
    """One SQLite writer at a time in this process; a waiting writer gets its turn the moment
    the last one ends (no polling).

    A connection takes the gate before its first write statement (pysqlite opens the write
    transaction right there) and gives it back when the transaction ends: commit, rollback or
    the pool's reset when a connection comes back unfinished. Other processes writing the same
    file still meet SQLite's own lock and busy timeout.
    """

    KEY = "holds_write_gate"

    def __init__(self, timeout_s: float) -> None:
        self.timeout_s = timeout_s
        self._lock = threading.Lock()

    def install(self, engine: Engine) -> None:
        event.listen(engine, "before_cursor_execute", self._before_execute)
        event.listen(engine, "commit", self._on_end)
        event.listen(engine, "rollback", self._on_end)
        event.listen(engine.pool, "reset", self._on_reset)
        event.listen(engine.pool, "checkin", self._on_checkin)

    @property
    def held(self) -> bool:
        return self._lock.locked()

    def _take(self, info: dict[str, Any], statement: str, parameters: Any) -> None:
        if info.get(self.KEY) or not statement.lstrip()[:7].upper().startswith(WRITES):
            return
        if not self._lock.acquire(timeout=self.timeout_s):
            raise OperationalError(statement, parameters, sqlite3.OperationalError(
                f"database is locked (no write turn within {self.timeout_s:.0f} s)"))
        info[self.KEY] = True

    def _give_back(self, info: dict[str, Any]) -> None:
        if info.pop(self.KEY, False):
            self._lock.release()

    def _before_execute(self, conn: Any, _cursor: Any, statement: str, parameters: Any,
                        _context: Any, _many: bool) -> None:
        self._take(conn.info, statement, parameters)

    def _on_end(self, conn: Any) -> None:
        # fires just before the commit or rollback itself: a writer that gets in during that
        # moment meets SQLite's busy handler for a millisecond, no more
        self._give_back(conn.info)

    def _on_reset(self, _dbapi: Any, record: Any, _state: Any = None) -> None:
        self._give_back(record.info)

    def _on_checkin(self, _dbapi: Any, record: Any) -> None:
        self._give_back(record.info)


def session_factory(engine: Engine) -> sessionmaker[Session]:
    return sessionmaker(engine, expire_on_commit=False)


def alembic_config(url: str) -> Any:
    from alembic.config import Config

    config = Config(str(ROOT / "alembic.ini"))
    config.set_main_option("script_location", str(ROOT / "migrations"))
    config.attributes["database_url"] = normalise_url(url)
    return config


def migrate(url: str, revision: str = "head") -> None:
    """Bring the schema at ``url`` up to ``revision`` (idempotent)."""
    from alembic import command

    command.upgrade(alembic_config(url), revision)
