"""The trial service: start a round, play a turn, and what the participant may see of it.

The server is authoritative. The browser sends intents (move or detect, a direction, a sequence
number); the reply carries only the participant's side of the board: the public layout, their
own knowledge, where they have been, and what the robot did and said. Never the true slippery
cells, the robot's knowledge, its belief or the map's name (a name would let someone look the
map up).

Turns are idempotent: sequence number ``n`` is applied once; repeating it returns the stored
reply; anything else is a conflict. The robot's decision is computed before anything is
written, then the step and the new round state are written in one transaction guarded by the
round's last sequence number, so two copies of a request cannot both apply. The check and
the write are two short transactions: no database connection (and no SQLite write lock) is held
while the robot thinks.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any

from sqlalchemy.orm import Session

from backend.db import repo
from backend.db.models import Round, Step
from backend.domain.actions import HumanAction
from backend.domain.errors import IllegalActionError
from backend.domain.explanations import Fall, turn_notice
from backend.domain.grid import Direction, GridMap, Layout, cells_of
from backend.domain.rules import Game, WorldState
from backend.domain.turns import TurnOutcome, resolve_turn
from backend.domain.views import SENSOR_KNOWN, human_view, informative_actions, sensor_known_reason
from backend.study.decisions.engine import DecisionRequest, DecisionResult, grid_for, turn_seed
from backend.study.definitions.stored import round_params
from backend.study.errors import Conflict, InvalidRequest

DIRECTIONS = {d.name.lower(): d for d in Direction}


def game_for(round_: Round) -> Game:
    return Game(grid_for(round_.map_name, round_.map_text), round_params(round_.rules))


def world_of(round_: Round) -> WorldState:
    return WorldState(*round_.world)


def parse_action(action: str, direction: str) -> HumanAction:
    d = DIRECTIONS.get(direction)
    if d is None:
        raise InvalidRequest(f"direction must be one of {', '.join(DIRECTIONS)}",
                             detail={"direction": direction})
    if action == "move":
        return HumanAction.move(d)
    if action == "detect":
        return HumanAction.detect(d)
    raise InvalidRequest("action must be 'move' or 'detect'", detail={"action": action})


def action_name(action: HumanAction) -> str:
    return f"{'detect' if action.is_detect else 'move'}_{action.direction.name.lower()}"


# --- what the participant sees --------------------------------------------------------------
def board(round_: Round) -> dict[str, Any]:
    """The participant's side of the board for this round (safe to send to the browser)."""
    finished = round_.status == "finished"
    return {
        "round_id": round_.id,
        "kind": round_.kind,
        "status": round_.status,
        "next_seq": round_.last_seq + 1,
        **board_state(game_for(round_), world_of(round_)),
        "summary": summary(round_) if finished else None,
    }


def board_state(game: Game, state: WorldState) -> dict[str, Any]:
    """The public layout and the participant's own knowledge in ``state`` (also what the
    admin replay draws, frame by frame)."""
    view = human_view(game, state)
    lay = game.layout
    return {
        "rows": lay.n_rows,
        "cols": lay.n_cols,
        "start": lay.start,
        "goal": lay.goal,
        "holes": list(cells_of(lay.holes)),
        "fog": list(cells_of(lay.fog)),
        "position": view.pos,
        "believed_slippery": list(cells_of(view.believed_slippery)),
        "visited": list(cells_of(view.visited)),
        # cells whose truth the participant learnt without walking on them: slippery ones
        # (the sensor showed it, or they fell in) and those the sensor showed safe
        "known_slippery": list(cells_of(view.known_slippery)),
        "checked_safe": list(cells_of(view.checked_safe)),
        "steps_used": view.steps_used,
        "max_steps": game.params.max_steps,
        "falls": view.falls,
        "detections": view.detections,
        "sensor_left": view.sensor_left,
        "detection_steps": game.params.detection_steps,
        "score": game.score(state),
        "legal_actions": [action_name(a) for a in view.legal_actions],
        "done": state.done,
        "reached_goal": state.reached_goal,
    }


def summary(round_: Round) -> dict[str, Any]:
    return {"reached_goal": round_.reached_goal, "steps_used": round_.steps_used,
            "falls": round_.falls, "detections": round_.detections, "score": round_.score}


def turn_view(outcome: TurnOutcome) -> dict[str, Any]:
    message = outcome.message
    return {
        "human_action": action_name(outcome.human_action),
        "robot_action": outcome.effective_robot_action.name.lower(),
        "robot_direction": (outcome.robot_direction.name.lower()
                            if outcome.robot_direction is not None else None),
        "intervened": outcome.effective_robot_action.intervenes,
        "message": message.text,
        "explanation": message.explanation,
        "pos_before": outcome.pos_before,
        "pos_after": outcome.pos_after,
        "fell": outcome.fell,
        "detected_slippery": outcome.detected_slippery,
        "reached_goal": outcome.reached_goal,
        "step_cost": outcome.step_cost,
        "reward": outcome.reward.total,
    }


def turn_wording(outcome: TurnOutcome, layout: Layout) -> dict[str, str | None]:
    """The message's title and outcome sentences, beside ``message`` and ``explanation``:
    with them the reply carries every sentence the participant reads about the turn. A fall
    names only the cell fallen into (a hole on the public map, or the slippery cell the
    participant sees from then on), and after a take-control says it was the robot's own move
    (in the words of its explanation, when that said the move was a risk)."""
    fall = None
    if outcome.fell:
        into_hole = outcome.target >= 0 and bool(layout.holes >> outcome.target & 1)
        fall = Fall.HOLE if into_hole else Fall.SLIPPERY
    notice = turn_notice(outcome.human_action, outcome.effective_robot_action.kind, fall=fall,
                         detected_slippery=outcome.detected_slippery,
                         reached_goal=outcome.reached_goal, round_over=outcome.after.done,
                         risked=outcome.message.said_risky)
    return {"title": notice.title, "outcome": notice.outcome}


# --- starting and playing -------------------------------------------------------------------
def initial_world(grid: GridMap, rules: dict[str, Any]) -> list[Any]:
    game = Game(grid, round_params(rules))
    return list(game.initial_state())


@dataclass(frozen=True)
class PendingTurn:
    """A checked proposal waiting for the robot: what writing the turn needs once it answers.
    No database connection is held while the robot thinks."""

    round_: Round  # as it was read (detached): only a turn changes it, and the write is
    seq: int       # guarded by its sequence number, so it is still current if the write lands
    participant_id: int
    proposal: int
    request: DecisionRequest
    received: datetime
    started: float  # time.monotonic() when the proposal arrived


def begin_turn(round_: Round, *, seq: int, action: str,
               direction: str) -> PendingTurn | int:
    """Check a proposal against the round (reads only). Returns the pending turn, or the
    sequence number of a stored step when ``seq`` repeats the last one (answer it as stored)."""
    if seq == round_.last_seq and seq > 0:
        return seq
    if seq != round_.last_seq + 1:
        raise Conflict(f"expected sequence number {round_.last_seq + 1}, got {seq}",
                       code="stale_sequence", detail={"next_seq": round_.last_seq + 1})
    if round_.status != "playing":
        raise Conflict("this round is over", code="round_over")
    received = datetime.now(UTC)
    started = time.monotonic()
    game = game_for(round_)
    state = world_of(round_)
    proposal = parse_action(action, direction)
    try:
        game.check_human_action(state, int(proposal))
    except IllegalActionError as error:
        raise InvalidRequest(str(error), code="illegal_action",
                             detail={"legal_actions": legal_names(game, state)}) from None
    if proposal.is_detect:
        check_sensor_target(game, state, proposal)
    request = DecisionRequest(settings=round_.policy_settings, map_name=round_.map_name,
                              map_text=round_.map_text, rules=round_.rules,
                              map_source=round_.map_source,
                              world=tuple(round_.world),
                              human_action=int(proposal), policy_state=round_.policy_state,
                              seed=turn_seed(round_.seed, round_.turns))
    return PendingTurn(round_=round_, seq=seq, participant_id=round_.participant_id,
                       proposal=int(proposal), request=request, received=received,
                       started=started)


def legal_names(game: Game, state: WorldState) -> list[str]:
    """The actions the participant's board offers (the sensor only where it can tell them
    something)."""
    return [action_name(a) for a in informative_actions(game, state)]


def check_sensor_target(game: Game, state: WorldState, proposal: HumanAction) -> None:
    """Refuse a sensor check that could tell the participant nothing (a hole, the start, the
    goal, or a cell whose truth they already know): it would cost steps and points for no
    reading. Judged on the participant's own board, so the refusal reveals nothing hidden."""
    lay = game.layout
    target = lay.step_table[state.pos][proposal.direction]
    reason = sensor_known_reason(lay, state.revealed, state.visited, target)
    if reason is None:
        return
    raise InvalidRequest(
        f"The sensor cannot tell you anything new about that cell: {SENSOR_KNOWN[reason]}.",
        code="sensor_target_known",
        detail={"direction": proposal.direction.name.lower(), "cell": target,
                "reason": reason, "legal_actions": legal_names(game, state)})


def stored_reply(session: Session, round_id: int, seq: int) -> dict[str, Any]:
    stored = repo.step_by_seq(session, round_id, seq)
    if stored is None:
        raise Conflict("another request changed this round", code="stale_sequence")
    return stored.response


def hold_s(pending: PendingTurn) -> float:
    """Equal decision time: a condition with ``min_decision_time_s`` answers no sooner, so a
    fast robot cannot be told apart by its speed. Returns how much longer to wait."""
    wait = pending.request.settings.get("min_decision_time_s")
    if not wait:
        return 0.0
    return max(0.0, float(wait) - (time.monotonic() - pending.started))


def finish_turn(session: Session, pending: PendingTurn, decision: DecisionResult, *,
                client_rt_ms: float | None) -> dict[str, Any]:
    """Write the turn (guarded by the round's sequence number, no re-reads) and return the
    participant's reply. A copy of the request that won the race is answered as it was."""
    round_, seq = pending.round_, pending.seq
    game = game_for(round_)
    outcome = resolve_turn(game, world_of(round_), pending.proposal, decision.action)
    after = outcome.after
    values: dict[str, Any] = {
        "last_seq": seq, "world": list(after), "policy_state": decision.policy_state,
        "turns": round_.turns + 1, "steps_used": after.steps, "falls": after.falls,
        "detections": after.detections, "reached_goal": after.reached_goal,
        "interventions": round_.interventions + int(outcome.effective_robot_action.intervenes)}
    if after.done:
        values.update(status="finished", score=game.score(after), finished_at=datetime.now(UTC))
    turns_before = round_.turns
    for name, value in values.items():  # the detached copy, for the reply's board
        setattr(round_, name, value)
    turn = {**turn_view(outcome), **turn_wording(outcome, game.layout)}
    reply: dict[str, Any] = {"seq": seq, "turn": turn, "board": board(round_)}
    info = decision.info
    step = Step(
        round_id=round_.id, index=turns_before, seq=seq,
        human_action=action_name(outcome.human_action),
        human_response=outcome.response.name.lower(),
        robot_action=outcome.effective_robot_action.name.lower(),
        robot_direction=turn["robot_direction"],
        robot_message=outcome.message.text, explanation=outcome.message.explanation,
        pos_before=outcome.pos_before, pos_after=outcome.pos_after, fell=outcome.fell,
        revealed=list(cells_of(outcome.newly_revealed)), reward=outcome.reward.total,
        reward_parts=outcome.reward._asdict(), steps_after=after.steps, done=after.done,
        received_at=pending.received, decided_at=datetime.now(UTC), client_rt_ms=client_rt_ms,
        decision_ms=decision.seconds * 1000.0, n_sims=decision.n_sims,
        # what the participant waited: worker queue, the robot and the equal-time hold
        response_ms=(time.monotonic() - pending.started) * 1000.0,
        belief=info.get("belief"), decision_info=_jsonable(info), fallback=decision.fallback,
        response=reply)
    # everything is computed before the first write, so SQLite's write turn is short
    if not repo.advance_round(session, round_.id, expected_seq=seq - 1, values=values):
        session.rollback()
        return stored_reply(session, round_.id, seq)
    session.add(step)
    return reply


def _jsonable(info: dict[str, Any]) -> dict[str, Any]:
    return {str(k): v for k, v in info.items()}
