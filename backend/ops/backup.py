"""Consistent backups of the study database while the server runs.

SQLite: the online backup API copies one snapshot page by page (writers carry on; a plain
``cp`` of a WAL database can miss committed rows or tear a page), then the copy is verified
with ``PRAGMA integrity_check``. PostgreSQL: ``pg_dump --format=custom`` (one transaction
snapshot; restore with ``pg_restore``).
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from collections.abc import Sequence
from datetime import UTC, datetime
from pathlib import Path

from sqlalchemy.engine import make_url

from backend.db.engine import normalise_url
from backend.db.ops_queries import sqlite_online_backup, sqlite_path, sqlite_quick_check
from backend.ops.cli import command_parser, database_url


class BackupError(Exception):
    """A backup that could not be made; the message says why and what to do."""


def backup_target(out: Path, suffix: str, now: datetime | None = None) -> Path:
    """``out`` itself when it ends in ``suffix`` (``.db`` or ``.dump``), otherwise a folder
    that gets a time-stamped file; never an existing file (a backup must not overwrite an
    older one)."""
    if out.suffix != suffix:
        stamp = (now or datetime.now(UTC)).strftime("%Y%m%dT%H%M%SZ")
        out.mkdir(parents=True, exist_ok=True)
        out = out / f"study-{stamp}{suffix}"
    if out.exists():
        raise BackupError(f"{out} already exists; choose another name or a folder")
    out.parent.mkdir(parents=True, exist_ok=True)
    return out


def libpq_url(url: str) -> str:
    """The SQLAlchemy URL as libpq (pg_dump) reads it: no ``+psycopg`` driver part."""
    parsed = make_url(normalise_url(url))
    return parsed.set(drivername="postgresql").render_as_string(hide_password=False)


def backup_sqlite(source: Path, out: Path) -> Path:
    target = backup_target(out, ".db")
    try:
        sqlite_online_backup(source, target)
    except FileNotFoundError as error:
        raise BackupError(f"{error}; check STUDY_DATABASE_URL") from None
    verdict = sqlite_quick_check(target)
    if verdict != "ok":
        raise BackupError(f"the copy {target} failed PRAGMA integrity_check: {verdict}")
    return target


def backup_postgresql(url: str, out: Path, *, schema: str | None = None,
                      pg_dump: str | None = None) -> Path:
    program = pg_dump or shutil.which("pg_dump")
    if program is None:
        raise BackupError("pg_dump is not installed (Debian: apt-get install postgresql-client; "
                          "use the same major version as the server)")
    target = backup_target(out, ".dump")
    command = [program, "--format=custom", "--no-owner", f"--file={target}",
               f"--dbname={libpq_url(url)}"]
    if schema:
        command.append(f"--schema={schema}")
    result = subprocess.run(command, capture_output=True, text=True, check=False)
    if result.returncode != 0:
        target.unlink(missing_ok=True)
        raise BackupError(f"pg_dump failed ({result.returncode}): {result.stderr.strip()}")
    return target


def backup(url: str, out: Path, *, schema: str | None = None) -> Path:
    """Back up the database at ``url`` into ``out``; returns the file written."""
    backend = make_url(normalise_url(url)).get_backend_name()
    if backend == "sqlite":
        source = sqlite_path(url)
        if source is None:
            raise BackupError("an in-memory SQLite database cannot be backed up")
        return backup_sqlite(source, out)
    if backend == "postgresql":
        return backup_postgresql(url, out, schema=schema)
    raise BackupError(f"no backup method for {backend!r} databases (SQLite and PostgreSQL)")


def backup_main(argv: Sequence[str]) -> int:
    """``python -m backend backup``: exit 0 and print the file written, or 1 with the reason."""
    parser = command_parser("backup", __doc__, [
        "python -m backend backup --out backups/",
        "STUDY_DATABASE_URL=postgresql://study@db/study python -m backend backup "
        "--out /srv/backups/",
        "python -m backend check --database-url sqlite:///backups/study-20261213T224946Z.db"
        "   # verify a copy"])
    parser.add_argument("--out", type=Path, default=Path("backups/"),
                        help="a folder (a time-stamped file goes in it), or a new file ending "
                             "in .db (SQLite) or .dump (PostgreSQL); default backups/")
    parser.add_argument("--schema", help="PostgreSQL only: dump just this schema")
    args = parser.parse_args(argv)
    url = database_url(args)
    try:
        target = backup(url, args.out, schema=args.schema)
    except BackupError as error:
        print(f"backup failed: {error}", file=sys.stderr)
        return 1
    print(f"backup written: {target}")
    return 0
