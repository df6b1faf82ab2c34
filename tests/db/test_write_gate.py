"""SQLite writers in one process queue on ``WriteGate``: one at a time, the turn handed on the
moment a transaction ends however it ends, and a clear "database is locked" (answered as 503
``database_busy``) when no turn comes in time."""

from __future__ import annotations

import gc
import threading
import time
from pathlib import Path

import pytest
from sqlalchemy import Engine, create_engine, text
from sqlalchemy.exc import OperationalError

from backend.api.errors import is_transient
from backend.db.engine import WriteGate, make_engine


def _gated(path: Path, gate_timeout_s: float) -> tuple[Engine, WriteGate]:
    # a short gate, so a turn that was never handed on fails fast
    engine = create_engine(f"sqlite:///{path}", connect_args={"check_same_thread": False})
    gate = WriteGate(gate_timeout_s)
    gate.install(engine)
    with engine.begin() as connection:
        connection.execute(text("CREATE TABLE t (id INTEGER PRIMARY KEY, v INTEGER)"))
    return engine, gate


def _engine(path: Path, gate_timeout_s: float) -> Engine:
    return _gated(path, gate_timeout_s)[0]


def _write(engine: Engine, value: int) -> None:
    with engine.begin() as connection:
        connection.execute(text("INSERT INTO t (v) VALUES (:v)"), {"v": value})


def test_the_turn_is_handed_on_however_a_transaction_ends(tmp_path: Path) -> None:
    engine, gate = _gated(tmp_path / "gate.db", gate_timeout_s=0.5)
    _write(engine, 1)  # commit
    assert not gate.held
    with engine.connect() as connection:  # explicit rollback
        connection.execute(text("INSERT INTO t (v) VALUES (2)"))
        assert gate.held
        connection.rollback()
    assert not gate.held
    with engine.connect() as connection:  # closed unfinished (rolled back on close)
        connection.execute(text("INSERT INTO t (v) VALUES (3)"))
    assert not gate.held
    abandoned = engine.connect()  # never closed: the pool resets it when it is collected
    abandoned.execute(text("INSERT INTO t (v) VALUES (33)"))
    del abandoned
    gc.collect()
    assert not gate.held
    with pytest.raises(ZeroDivisionError), engine.begin() as connection:  # an error mid-way
        connection.execute(text("INSERT INTO t (v) VALUES (4)"))
        raise ZeroDivisionError
    assert not gate.held
    _write(engine, 5)
    with engine.connect() as connection:
        assert connection.execute(text("SELECT v FROM t ORDER BY id")).scalars().all() == [1, 5]
    engine.dispose()


def test_a_second_writer_waits_for_the_first_to_finish(tmp_path: Path) -> None:
    engine = _engine(tmp_path / "gate.db", gate_timeout_s=5.0)
    holding, order = threading.Event(), []

    def first() -> None:
        with engine.begin() as connection:
            connection.execute(text("INSERT INTO t (v) VALUES (1)"))
            holding.set()
            time.sleep(0.3)
            order.append("first commits")

    thread = threading.Thread(target=first)
    thread.start()
    holding.wait(5)
    started = time.monotonic()
    _write(engine, 2)
    order.append("second wrote")
    waited = time.monotonic() - started
    thread.join()
    assert order == ["first commits", "second wrote"]
    assert waited >= 0.2
    engine.dispose()


def test_no_turn_in_time_is_a_transient_database_error(tmp_path: Path) -> None:
    engine = _engine(tmp_path / "gate.db", gate_timeout_s=0.2)
    holding, release = threading.Event(), threading.Event()

    def hold() -> None:
        with engine.begin() as connection:
            connection.execute(text("INSERT INTO t (v) VALUES (1)"))
            holding.set()
            release.wait(5)

    thread = threading.Thread(target=hold)
    thread.start()
    holding.wait(5)
    try:
        with pytest.raises(OperationalError) as raised:
            _write(engine, 2)
    finally:
        release.set()
        thread.join()
    assert "database is locked" in str(raised.value.orig)
    assert is_transient(raised.value)  # so the API answers 503 with Retry-After
    _write(engine, 3)  # and the gate works again
    engine.dispose()


def test_reads_never_wait_for_the_gate(tmp_path: Path) -> None:
    engine = make_engine(f"sqlite:///{tmp_path / 'gate.db'}")
    with engine.begin() as connection:
        connection.execute(text("CREATE TABLE t (id INTEGER PRIMARY KEY, v INTEGER)"))
    with engine.connect() as writer:
        writer.execute(text("INSERT INTO t (v) VALUES (1)"))  # holds the turn, uncommitted
        started = time.monotonic()
        with engine.connect() as reader:
            assert reader.execute(text("SELECT count(*) FROM t")).scalar() == 0
        assert time.monotonic() - started < 1.0
        writer.commit()
    engine.dispose()
