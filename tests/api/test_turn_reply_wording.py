"""Every turn reply carries every sentence the participant reads about the turn: the
robot's ``message`` and ``explanation``, and the message's ``title`` and ``outcome`` (the
browser composes none of them). A repeated request answers with the same words."""

from __future__ import annotations

from typing import Any

from fastapi.testclient import TestClient

from tests.api.test_flow import _enter, _to_first_round
from tests.api.walker import walk

TITLES = {"interrupt": "The robot stopped your move", "interrupt_explain":
          "The robot stopped your move", "take_control": "The robot took control",
          "take_control_explain": "The robot took control"}
STEP = {"up": (-1, 0), "right": (0, 1), "down": (1, 0), "left": (0, -1)}


def fell_into(turn: dict[str, Any], board: dict[str, Any]) -> int:
    direction = turn["robot_direction"] or turn["human_action"].removeprefix("move_")
    r, c = divmod(turn["pos_before"], board["cols"])
    dr, dc = STEP[direction]
    return int((r + dr) * board["cols"] + c + dc)


def fall_sentence(turn: dict[str, Any], into_hole: bool) -> str:
    """A fall on the robot's own take-control move names the ice the robot moved onto, as a
    risk when its explanation said it would cross ice it thinks slippery."""
    if into_hole:
        return "The robot fell into a hole."
    if not turn["robot_action"].startswith("take_control"):
        return "The ice was slippery: the robot slipped into the water."
    if "takes us onto ice I think is slippery" in (turn["explanation"] or ""):
        return "The ice the robot risked was slippery: it slipped into the water."
    return "The ice the robot moved onto was slippery: it slipped into the water."


def test_a_walk_through_the_study_gets_its_words_from_the_server(client: TestClient) -> None:
    _, _, seen = walk(client, "demo")
    replies = [page for page in seen if "turn" in page]
    assert replies
    for reply in replies:
        turn, board = reply["turn"], reply["board"]
        assert {"message", "explanation", "title", "outcome"} <= set(turn)
        title, outcome = turn["title"], turn["outcome"]
        if turn["fell"]:
            cell = fell_into(turn, board)
            what = fall_sentence(turn, cell in board["holes"])
            assert outcome is not None and outcome.startswith(what)
        if turn["robot_action"] in TITLES:
            assert title == TITLES[turn["robot_action"]]
        elif turn["fell"]:
            assert title == "A fall: back to the start"
        elif turn["reached_goal"]:
            assert title == "You reached the goal!" and outcome is None
        else:
            assert title is None
        if turn["reached_goal"] and turn["robot_action"] in TITLES:
            assert outcome is not None and outcome.endswith("You reached the goal!")
        if board["done"] and not turn["reached_goal"]:
            assert outcome is not None and outcome.endswith(
                "No steps are left: the round is over.")
        if not (turn["fell"] or turn["reached_goal"] or board["done"]):
            assert outcome is None
    assert any(r["board"]["done"] for r in replies)


def test_a_sensor_reading_is_worded_and_a_repeat_says_the_same(client: TestClient) -> None:
    headers = _enter(client)
    board = _to_first_round(client, headers)["board"]
    detect = next(a for a in board["legal_actions"] if a.startswith("detect_"))
    body = {"seq": board["next_seq"], "action": "detect",
            "direction": detect.removeprefix("detect_")}
    url = f"/api/v1/rounds/{board['round_id']}/actions"
    reply = client.post(url, headers=headers, json=body)
    assert reply.status_code == 200, reply.text
    turn = reply.json()["turn"]
    assert turn["title"] == "Sensor result"
    verdict = "slippery" if turn["detected_slippery"] else "safe"
    assert turn["outcome"] == f"The sensor shows: that cell is {verdict}."
    assert turn["message"].startswith("You used the sensor on ")
    repeat = client.post(url, headers=headers, json=body)
    assert repeat.status_code == 200 and repeat.json() == reply.json()
