"""Walk one participant through a whole study over the HTTP API (what a careful human does)."""

from __future__ import annotations

import secrets
from collections import deque
from typing import Any

from fastapi.testclient import TestClient

from backend.domain.grid import Direction
from backend.study.definitions import INSTRUMENTS_DIR
from backend.study.definitions.instruments import SingleChoiceItem, load_instrument

STEP = {Direction.UP: (-1, 0), Direction.RIGHT: (0, 1), Direction.DOWN: (1, 0),
        Direction.LEFT: (0, -1)}


def valid_answers(instrument: dict[str, Any]) -> dict[str, Any]:
    answers: dict[str, Any] = {}
    for item in instrument["items"]:
        kind = item["type"]
        if kind in ("likert", "semantic_differential"):
            answers[item["id"]] = item["points"]
        elif kind == "single_choice":
            answers[item["id"]] = item["options"][0]["value"]
        elif kind == "number":
            answers[item["id"]] = item.get("min") if item.get("min") is not None else 30
        else:
            answers[item["id"]] = "no comment"
    return answers


def right_answers(instrument: dict[str, Any]) -> dict[str, Any]:
    """A comprehension check answered as someone who read the instructions would (from the
    instrument's file: the page does not carry the right answers)."""
    defined = load_instrument(INSTRUMENTS_DIR / f"{instrument['id']}.yaml")
    return {item.id: item.correct for item in defined.items
            if isinstance(item, SingleChoiceItem)}


def answer_page(client: TestClient, page: dict[str, Any], headers: dict[str, str],
                free_text: str = "no comment") -> dict[str, Any]:
    """Answer one page that is not a round as a careful participant does; the next page."""
    kind = page["kind"]
    if kind == "consent":
        reply = client.post("/api/v1/me/consent", json={"agree": True}, headers=headers)
    elif kind == "questionnaire":
        instrument = page["instrument"]
        answers = valid_answers(instrument)
        answers.update({item["id"]: free_text for item in instrument["items"]
                        if item["type"] == "text"})
        reply = client.post(f"/api/v1/me/questionnaires/{instrument['id']}",
                            json={"answers": answers}, headers=headers)
    elif kind == "comprehension":
        reply = client.post("/api/v1/me/comprehension", headers=headers,
                            json={"answers": right_answers(page["instrument"])})
        assert reply.status_code == 200, reply.text
        assert reply.json()["result"]["passed"], reply.text
        return dict(reply.json()["page"])
    elif kind in ("instructions", "transition", "debrief"):
        reply = client.post("/api/v1/me/continue", headers=headers)
    elif kind == "ranking":
        keys = [robot["key"] for robot in page["conditions"]]
        reply = client.post("/api/v1/me/ranking", headers=headers,
                            json={"ranking": keys[::-1], "confirm_unchanged": True})
    else:
        raise AssertionError(f"unexpected page {kind}")
    assert reply.status_code == 200, reply.text
    return dict(reply.json())


def distances_to_goal(board: dict[str, Any], avoid: set[int]) -> dict[int, int]:
    """Steps from each cell to the goal over cells the participant would not avoid."""
    rows, cols = board["rows"], board["cols"]
    dist = {board["goal"]: 0}
    queue = deque([board["goal"]])
    while queue:
        cell = queue.popleft()
        r, c = divmod(cell, cols)
        for dr, dc in STEP.values():
            nr, nc = r + dr, c + dc
            nxt = nr * cols + nc
            if 0 <= nr < rows and 0 <= nc < cols and nxt not in dist and nxt not in avoid:
                dist[nxt] = dist[cell] + 1
                queue.append(nxt)
    return dist


def greedy_move(board: dict[str, Any]) -> tuple[str, str]:
    """A legal move along a shortest path to the goal that avoids holes and the cells the
    participant believes slippery (straight-line distance when no such path exists)."""
    cols = board["cols"]
    pos, goal = board["position"], board["goal"]
    r, c = divmod(pos, cols)
    gr, gc = divmod(goal, cols)
    legal = [a for a in board["legal_actions"] if a.startswith("move_")]
    avoid = set(board["holes"]) | set(board["believed_slippery"])
    dist = distances_to_goal(board, avoid)
    ranked = []
    for name in legal:
        d = Direction[name.removeprefix("move_").upper()]
        dr, dc = STEP[d]
        cell = (r + dr) * cols + (c + dc)
        straight = abs(r + dr - gr) + abs(c + dc - gc)
        ranked.append((cell in avoid, dist.get(cell, 1000 + straight), name))
    ranked.sort()
    return "move", ranked[0][2].removeprefix("move_")


def play_round(client: TestClient, page: dict[str, Any], headers: dict[str, str],
               max_turns: int = 200, log: list[dict[str, Any]] | None = None,
               ) -> dict[str, Any]:
    board = page["board"]
    seq = board["next_seq"]
    for _ in range(max_turns):
        if board["done"]:
            break
        action, direction = greedy_move(board)
        reply = client.post(f"/api/v1/rounds/{board['round_id']}/actions", headers=headers,
                            json={"seq": seq, "action": action, "direction": direction,
                                  "client_rt_ms": 420.0})
        assert reply.status_code == 200, reply.text
        board = reply.json()["board"]
        if log is not None:
            log.append(reply.json())
        seq += 1
    assert board["done"]
    return board


def walk(client: TestClient, slug: str, recruitment: dict[str, str] | None = None,
         ) -> tuple[dict[str, Any], dict[str, str], list[dict[str, Any]]]:
    """Enter, then answer every page until completion; returns the completion page, the auth
    headers and every page body seen."""
    # a Prolific-style id of its own unless given (the Prolific studies require one)
    recruitment = recruitment or {"PROLIFIC_PID": secrets.token_hex(12)}
    entry = client.post(f"/api/v1/studies/{slug}/participants",
                        json={"recruitment": recruitment})
    assert entry.status_code == 201, entry.text
    headers = {"Authorization": f"Bearer {entry.json()['token']}"}
    page = entry.json()["page"]
    seen = [page]
    for _ in range(200):
        kind = page["kind"]
        if kind == "complete":
            return page, headers, seen
        if kind == "round":
            final = play_round(client, page, headers, log=seen)
            seen.append({"kind": "round_end", "board": final})
            started = client.post("/api/v1/me/round", headers=headers)
            assert started.status_code == 200 and started.json() == final
            reply = client.post("/api/v1/me/continue", headers=headers)
            assert reply.status_code == 200, reply.text
            page = reply.json()
        else:
            page = answer_page(client, page, headers)
        seen.append(page)
    raise AssertionError("the study never completed")
