"""Replay a logged round, frame by frame, for the experimenter (never for a participant).

A round replays from its map, its rules and its log: the world is deterministic given the
human's proposal and the robot's effective answer, both stored on every step. Each frame holds
what the participant saw (the same board JSON as the game page, so the browser draws it with
the same renderer) plus what only an experimenter may see: the true slippery cells, the
robot's own knowledge and its belief about the participant's compliance.

Every replayed step is checked against its log (positions, steps used, falls, reward) and the
last frame against the round's stored state, so a replay that disagrees with the data says so
instead of drawing something that never happened. ``decisions_reproduced`` goes one step
further: it recomputes every robot decision from the round's seed (exact for count-bounded
searches; a time-bounded search may legitimately run a different number of simulations).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

from sqlalchemy.orm import Session

from backend.db import repo
from backend.db.models import Round, Step, Study
from backend.domain.actions import HumanAction, RobotAction
from backend.domain.errors import IllegalActionError
from backend.domain.grid import Direction, cells_of
from backend.domain.mapfile import format_map_text
from backend.domain.rules import Game, WorldState
from backend.domain.turns import resolve_turn
from backend.study.decisions.engine import DecisionRequest, compute_decision, turn_seed
from backend.study.definitions.sections import GeneratedMapsConfig
from backend.study.definitions.stored import round_params
from backend.study.errors import NotFound
from backend.study.participation.game import board_state, game_for, world_of
from backend.study.participation.maps import regenerate


@dataclass(frozen=True)
class Mismatch:
    step_index: int
    field: str
    logged: Any
    replayed: Any

    def as_dict(self) -> dict[str, Any]:
        return {"step_index": self.step_index, "field": self.field,
                "logged": self.logged, "replayed": self.replayed}


def logged_human_action(name: str) -> HumanAction:
    """``move_up`` / ``detect_left`` (the step log's spelling) back to a HumanAction."""
    verb, _, direction = name.partition("_")
    d = Direction[direction.upper()]
    return HumanAction.detect(d) if verb == "detect" else HumanAction.move(d)


def _frame(game: Game, state: WorldState) -> dict[str, Any]:
    return {
        "board": board_state(game, state),
        "true_slippery": list(cells_of(game.grid.slippery)),
        "robot_believed": list(cells_of(game.robot_believed(state))),
    }


def _step_record(step: Step) -> dict[str, Any]:
    belief = step.belief or {}
    return {
        "index": step.index, "seq": step.seq,
        "human_action": step.human_action, "human_response": step.human_response,
        "robot_action": step.robot_action, "robot_direction": step.robot_direction,
        "message": step.robot_message, "explanation": step.explanation,
        "pos_before": step.pos_before, "pos_after": step.pos_after, "fell": step.fell,
        "reward": step.reward, "steps_after": step.steps_after, "done": step.done,
        "decision_ms": step.decision_ms, "n_sims": step.n_sims, "fallback": step.fallback,
        "client_rt_ms": step.client_rt_ms,
        "mean_compliance": belief.get("mean_compliance"),
    }


def replay_round(session: Session, round_id: int) -> dict[str, Any]:
    """The round's frames (one before the first turn, one after each), its steps, and any
    disagreement between the replay and the log."""
    round_ = repo.round_by_id(session, round_id)
    if round_ is None:
        raise NotFound("no such round", detail={"round_id": round_id})
    steps = list(repo.steps_of(session, round_id))
    game = game_for(round_)
    state = game.initial_state()
    frames = [_frame(game, state)]
    mismatches: list[Mismatch] = []
    for step in steps:
        try:
            outcome = resolve_turn(game, state, int(logged_human_action(step.human_action)),
                                   int(RobotAction[step.robot_action.upper()]))
        except (IllegalActionError, KeyError, ValueError) as error:
            # the log cannot have happened from here on: stop, and say where
            mismatches.append(Mismatch(step.index, "human_action", step.human_action,
                                       f"not possible here: {error}"))
            break
        replayed = {"pos_before": outcome.pos_before, "pos_after": outcome.pos_after,
                    "fell": outcome.fell, "steps_after": outcome.after.steps,
                    "reward": outcome.reward.total,
                    "robot_action": outcome.effective_robot_action.name.lower()}
        for field_name, value in replayed.items():
            logged = getattr(step, field_name)
            if logged != value:
                mismatches.append(Mismatch(step.index, field_name, logged, value))
        state = outcome.after
        frames.append(_frame(game, state))
    if len(frames) == len(steps) + 1:
        stored = world_of(round_)
        if state != stored:
            mismatches.append(Mismatch(len(steps), "final_state", list(stored), list(state)))
    return {
        "round": _round_record(round_),
        "map": map_record(session, round_, game),
        "frames": frames,
        "steps": [_step_record(step) for step in steps],
        "consistent": not mismatches,
        "mismatches": [m.as_dict() for m in mismatches],
    }


def participant_of_round(session: Session, round_id: int) -> dict[str, Any] | None:
    """Who played the round (for the replay page's heading and its link back)."""
    round_ = repo.round_by_id(session, round_id)
    participant = repo.participant_by_id(session, round_.participant_id) if round_ else None
    if participant is None:
        return None
    return {"public_id": participant.public_id, "study_slug": participant.study_slug,
            "external_id": participant.external_id, "is_bot": participant.is_bot}


def _round_record(round_: Round) -> dict[str, Any]:
    return {
        "id": round_.id, "index": round_.index, "kind": round_.kind,
        "main_index": round_.main_index, "map_name": round_.map_name,
        "condition_id": round_.condition_id, "policy": round_.policy, "style": round_.style,
        "seed": round_.seed, "status": round_.status, "score": round_.score,
        "steps_used": round_.steps_used, "falls": round_.falls,
        "detections": round_.detections, "reached_goal": round_.reached_goal,
        # the rules the replay applied: a round stored before a rule existed shows it off
        "policy_settings": round_.policy_settings, "rules": asdict(round_params(round_.rules)),
    }


def map_record(session: Session, round_: Round, game: Game) -> dict[str, Any]:
    """The map the round was played on: as stored (its text, where it came from, the hidden
    cells), as the participant saw it before the first move, and for a generated map whether
    its seed and the study's config regenerate exactly the stored map."""
    grid = game.grid
    return {
        "name": round_.map_name, "source": round_.map_source or "library (not stored)",
        "seed": round_.map_seed, "text": round_.map_text or format_map_text(grid),
        "as_seen": board_state(game, game.initial_state()),
        "true_slippery": list(cells_of(grid.slippery)),
        "human_errors": list(cells_of(grid.human_errors)),
        "robot_errors": list(cells_of(grid.robot_errors)),
        "robot_believed": list(cells_of(grid.robot_perceived_slippery)),
        "regenerated": _regenerates(session, round_),
    }


def _regenerates(session: Session, round_: Round) -> bool | None:
    """None for a map that was not generated; else whether regenerating agrees."""
    if round_.map_source != "generated" or round_.map_seed is None:
        return None
    participant = repo.participant_by_id(session, round_.participant_id)
    study = session.get(Study, participant.study_id) if participant is not None else None
    options = ((study.config or {}).get("maps") or {}).get("generate") if study else None
    if options is None:
        return False
    grid = regenerate(GeneratedMapsConfig.model_validate(options), round_.map_name,
                      round_.map_seed)
    return format_map_text(grid) == round_.map_text


def decisions_reproduced(round_: Round, steps: Sequence[Step]) -> list[Mismatch]:
    """Recompute every robot decision from the round's seed and the logged proposals; the
    steps whose recomputed answer differs from the log (fallback steps are skipped: the
    fallback, not the policy, answered them)."""
    game = game_for(round_)
    state = game.initial_state()
    policy_state: dict[str, Any] = {}
    mismatches: list[Mismatch] = []
    for step in steps:
        human = int(logged_human_action(step.human_action))
        decision = compute_decision(DecisionRequest(
            settings=round_.policy_settings, map_name=round_.map_name,
            map_text=round_.map_text, rules=round_.rules, map_source=round_.map_source,
            world=tuple(state), human_action=human, policy_state=policy_state,
            seed=turn_seed(round_.seed, step.index)))
        outcome = resolve_turn(game, state, human, decision.action)
        effective = outcome.effective_robot_action.name.lower()
        if step.fallback is None and effective != step.robot_action:
            mismatches.append(Mismatch(step.index, "robot_action", step.robot_action, effective))
        # continue along what really happened, so one difference does not cascade
        state = resolve_turn(game, state, human,
                             int(RobotAction[step.robot_action.upper()])).after
        policy_state = decision.policy_state if step.fallback is None else policy_state
    return mismatches
