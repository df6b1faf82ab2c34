"""Entry beyond what the robots can answer on time waits or is refused; the dashboard shows
the capacity, the live queue, response times and fallbacks per condition (SQLite and
PostgreSQL)."""

from __future__ import annotations

import re
import shutil
from collections.abc import Iterator
from datetime import UTC, datetime, timedelta
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import create_engine, select, update
from sqlalchemy.orm import Session

from backend.api.app import create_app
from backend.db.models import Participant, Step
from backend.settings import Settings
from tests.api.admin_helpers import sign_in, snapshot
from tests.api.walker import walk


def studies_with(folder: Path, block: str) -> Path:
    target = folder / "studies"
    shutil.copytree(Settings().study_dir, target)
    demo = target / "demo.yaml"
    demo.write_text(demo.read_text() + "\ncapacity:\n" + block)
    return target


@pytest.fixture(params=["wait", "refuse"])
def full_client(request: pytest.FixtureRequest, db_url: str,
                tmp_path: Path) -> Iterator[tuple[TestClient, Settings, str]]:
    folder = studies_with(tmp_path, f"  max_concurrent: 1\n  when_full: {request.param}\n")
    settings = Settings(database_url=db_url, planner_workers=0, study_dir=folder)
    with TestClient(create_app(settings)) as client:
        yield client, settings, request.param


def test_a_newcomer_beyond_capacity_waits_or_is_refused_and_nothing_is_written(
        full_client: tuple[TestClient, Settings, str]) -> None:
    client, settings, when_full = full_client
    assert client.get("/health").json()["capacity"]["demo"] == 1
    first = client.post("/api/v1/studies/demo/participants", json={"recruitment": {}})
    assert first.status_code == 201
    before = snapshot(settings)
    second = client.post("/api/v1/studies/demo/participants", json={"recruitment": {}})
    if when_full == "wait":
        assert second.status_code == 503 and second.json()["error"] == "study_busy"
        assert second.headers["Retry-After"] == "15"
        assert second.json()["detail"] == {"retry_after_s": 15, "capacity": 1}
        client.cookies.delete("study_session")  # a newcomer (this browser takes part)
        page = client.post("/study/demo/start", data={"PROLIFIC_PID": "p2"})
        assert page.status_code == 503 and 'id="holding-form"' in page.text
        assert 'name="PROLIFIC_PID" value="p2"' in page.text  # tries again as the same person
        assert "/static/js/holding.js" in page.text
    else:
        assert second.status_code == 403 and second.json()["error"] == "study_full_for_now"
    assert snapshot(settings) == before
    # once the first participant has been away longer than the active window, a place frees
    engine = create_engine(settings.database_url)
    with Session(engine) as session:
        session.execute(update(Participant).values(
            last_seen_at=datetime.now(UTC) - timedelta(seconds=121)))
        session.commit()
    engine.dispose()
    assert client.post("/api/v1/studies/demo/participants",
                       json={"recruitment": {}}).status_code == 201


def test_a_study_without_a_measured_capacity_lets_everyone_in(client: TestClient) -> None:
    # calibration is off in the tests (tests/conftest.py) and the demo says auto
    assert client.get("/health").json()["capacity"]["demo"] is None
    for _ in range(3):
        assert client.post("/api/v1/studies/demo/participants",
                           json={"recruitment": {}}).status_code == 201


def dashboard_card(client: TestClient) -> str:
    html = client.get("/admin").text
    demo = html[html.index('id="study-demo"'):]
    return demo[:demo.index("</section>")]


def test_the_dashboard_shows_capacity_response_times_and_fallbacks(
        db_url: str, tmp_path: Path) -> None:
    folder = studies_with(tmp_path, "  max_concurrent: 5\n")
    settings = Settings(database_url=db_url, planner_workers=0, study_dir=folder)
    with TestClient(create_app(settings)) as client:
        sign_in(client)
        card = dashboard_card(client)
        assert 'data-capacity="5"' in card and "Playing now: <strong>0</strong>" in card
        assert "No moves in the last 15 minutes." in card
        client.post("/api/v1/studies/demo/participants", json={"recruitment": {}})
        assert "Playing now: <strong>1</strong>" in dashboard_card(client)
        walk(client, "demo")
        card = dashboard_card(client)
        table = card[card.index('class="admin-table decisions-table"'):]
        rows = re.findall(r'<td class="mono">(\w+)</td><td class="num">(\d+)</td>', table)
        assert {name for name, _ in rows} >= {"bayes_pomcp", "interrupt_explain"}
        assert all(int(moves) > 0 for _, moves in rows)
        assert 'class="is-alert"' not in table and 'role="alert"' not in card
        engine = create_engine(settings.database_url)
        with Session(engine) as session:  # one turn that the fallback answered
            step = session.scalars(select(Step).order_by(Step.id)).first()
            assert step is not None
            step.fallback = "decision worker died"
            session.commit()
        engine.dispose()
        card = dashboard_card(client)
        assert 'role="alert">1' in card.replace("\n", "").replace("  ", "")
        assert 'class="is-alert"' in card


def test_the_dashboard_lists_each_machine_s_share(db_url: str, tmp_path: Path) -> None:
    from backend.study.decisions.capacity import WorkerMeasurement, combined, measure_costs

    settings = Settings(database_url=db_url, planner_workers=0,
                        study_dir=studies_with(tmp_path, "  when_full: wait\n"))
    app = create_app(settings)
    with TestClient(app) as client:
        sign_in(client)
        assert "Measured by the decision workers" not in dashboard_card(client)
        state = app.state.study
        config = state.studies["demo"].config
        costs = tuple(measure_costs(config, turns=5))
        state.capacity["demo"] = combined(config, [
            WorkerMeasurement("decisions-1@lab-a", 2, "a", 4, costs),
            WorkerMeasurement("decisions-8@web", 2, "w", 2, costs),
            WorkerMeasurement("decisions-9@web", 1, "w", 2, costs)], web_machine="w")
        card = " ".join(dashboard_card(client).split())
        lab, web = state.capacity["demo"].parts
        assert f"decisions-1@lab-a (2 processes) {lab.participants};" in card
        assert (f"decisions-8@web + decisions-9@web (3 processes, 1 counted on 2 cores) "
                f"{web.participants}.") in card
        assert f'data-capacity="{lab.participants + web.participants}"' in card
