"""Over HTTP: a sensor check that could tell the participant nothing (a hole, the start, the
goal, a cell already known) is refused with a 422 ``sensor_target_known`` and stores nothing;
the board never offers one."""

from __future__ import annotations

from typing import Any

from fastapi.testclient import TestClient
from sqlalchemy import func, select

from backend.db.models import Round, Step
from tests.api.test_flow import _enter, _to_first_round, sessions


def _stored(client: TestClient, round_id: int) -> tuple[int, int, int, int]:
    """(turns, steps used, last sequence number, step rows) of a round, from the database."""
    with sessions(client)() as session:
        round_ = session.get(Round, round_id)
        assert round_ is not None
        rows = session.scalar(select(func.count()).select_from(Step)
                              .where(Step.round_id == round_id))
        return round_.turns, round_.steps_used, round_.last_seq, int(rows or 0)


def _act(client: TestClient, headers: dict[str, str], board: dict[str, Any], action: str,
         direction: str) -> Any:
    return client.post(f"/api/v1/rounds/{board['round_id']}/actions", headers=headers,
                       json={"seq": board["next_seq"], "action": action,
                             "direction": direction})


def _refused(client: TestClient, headers: dict[str, str], board: dict[str, Any],
             direction: str) -> dict[str, Any]:
    before = _stored(client, board["round_id"])
    reply = _act(client, headers, board, "detect", direction)
    assert reply.status_code == 422, reply.text
    body: dict[str, Any] = reply.json()
    assert body["error"] == "sensor_target_known"
    assert body["message"].startswith("The sensor cannot tell you anything new")
    assert f"detect_{direction}" not in body["detail"]["legal_actions"]
    assert _stored(client, board["round_id"]) == before  # nothing was written
    again = client.get(f"/api/v1/rounds/{board['round_id']}", headers=headers).json()
    assert again == board  # and the board is as it was
    return body


def test_a_pointless_sensor_check_is_refused_and_changes_nothing(client: TestClient) -> None:
    # the demo round (SMALL1): start at the top left, a hole below the cell to its right
    headers = _enter(client)
    board = _to_first_round(client, headers)["board"]
    assert board["position"] == 0 and {"detect_right", "detect_down"} <= set(
        board["legal_actions"])
    checked = _act(client, headers, board, "detect", "right")
    assert checked.status_code == 200, checked.text
    board = checked.json()["board"]
    assert "detect_right" not in board["legal_actions"]  # the board no longer offers it
    assert board["checked_safe"] == [1] and board["known_slippery"] == []  # cell 1 is ice
    body = _refused(client, headers, board, "right")
    assert body["detail"]["reason"] == "known" and body["detail"]["cell"] == 1
    # after a sensor check the next move is the participant's own (the paper's rule)
    moved = _act(client, headers, board, "move", "right")
    assert moved.status_code == 200, moved.text
    board = moved.json()["board"]
    assert board["position"] == 1 and board["checked_safe"] == []  # now a visited cell
    assert not {"detect_left", "detect_down"} & set(board["legal_actions"])
    assert _refused(client, headers, board, "left")["detail"]["reason"] == "start"
    assert _refused(client, headers, board, "down")["detail"]["reason"] == "hole"
    assert _act(client, headers, board, "detect", "right").status_code == 200
