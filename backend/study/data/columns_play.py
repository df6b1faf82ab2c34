"""The columns of the two files about play, rounds.csv and steps.csv (see ``codebook``).

What counts as a fall follows ``backend/domain/rules.py``: a move (the participant's under
no-assist, or the robot's when it takes control) into a hole or onto slippery ice ends in a
fall; the team goes back to the start, the cell shows from then on and the fall costs
``alpha`` points. The steps' knowledge columns are the participant's own board before the
turn, as the server sent it to their browser (``game.board_state``): never the true slippery
cells nor the robot's beliefs.
"""

from __future__ import annotations

from typing import get_args

from backend.domain.actions import HumanAction, HumanResponse, RobotAction
from backend.domain.grid import Direction
from backend.study.data.cells import Column, boolean, integer, moment, number, string
from backend.study.definitions import PolicyName, StyleName

ROUND_KINDS = ("demo", "practice", "main")
INTERVENTIONS = tuple(a.name.lower() for a in RobotAction if a.intervenes)
# what the participant's board showed of the cell a proposal aimed at (steps.target_known_as)
TARGET_KNOWN = ("goal", "hole", "known_slippery", "known_safe", "looks_slippery", "unknown",
                "off_map")
CELL = "cell"
CELLS = "cells, ';'-joined (cell = row * map_cols + column, from 0)"
FALL = ("a move into a hole or onto slippery ice: the team goes back to the start cell and "
        "the cell shows as a hole or as slippery from then on")


def _lower(names: tuple[str, ...]) -> tuple[str, ...]:
    return tuple(n.lower() for n in names)


PARTICIPANT_ID = string("participant_id", "the participant's public id (participants.csv)",
                        required=True)
ROUND_ID = integer("round_id", "the round's id (rounds.csv)", required=True)

ROUND_COLUMNS: tuple[Column, ...] = (
    ROUND_ID,
    PARTICIPANT_ID,
    integer("round_index", "position among the participant's rounds, from 0 (as stored; "
                           "questionnaire contexts round_<round_index> use it)", required=True),
    integer("round_number", "the same position from 1, as the admin site numbers rounds",
            required=True),
    string("kind", "demo, practice or main round", ROUND_KINDS, required=True),
    integer("main_index", "position among the main rounds, from 0; empty otherwise"),
    integer("main_round_number", "position among the main rounds, from 1 (as the admin site "
                                 "shows it); empty otherwise"),
    string("condition_id", "the condition's id in the study config", required=True),
    string("condition_label", "the name participants saw for the robot", free=True),
    string("policy", "the robot's policy", get_args(PolicyName), required=True),
    string("style", "the heuristic's intervention style", get_args(StyleName)),
    string("map_name", "the map (never shown to participants); a generated map's name is "
                       "the study's gen-<k> or, per participant, <public id prefix>-<k>",
           required=True),
    string("map_source", "where the map came from: shipped (published with the code), "
                         "private (STUDY_MAPS_DIR) or generated; empty in rounds stored "
                         "before it was kept", ("shipped", "private", "generated")),
    integer("map_seed", "a generated map's seed (maps.generate regenerates it); empty for "
                        "library maps"),
    integer("map_rows", "the map's rows (shown to participants)"),
    integer("map_cols", "the map's columns (cell = row * map_cols + column)"),
    integer("start_cell", "the start cell (shown to participants)", CELL),
    integer("goal_cell", "the goal cell (shown to participants)", CELL),
    string("hole_cells", f"the holes, shown to participants from the start: {CELLS}"),
    string("fog_cells", f"cells in fog (their ice cannot be seen until known): {CELLS}"),
    string("slippery_cells", f"the truly slippery cells (never shown to participants): {CELLS}"),
    string("human_error_cells", "cells the participant's view gets wrong (slippery shown "
                                f"safe or the reverse): {CELLS}"),
    string("robot_error_cells", f"cells the robot's own map gets wrong: {CELLS}"),
    integer("seed", "the round's random seed (replays the robot's decisions)", required=True),
    string("status", "playing or finished", ("playing", "finished"), required=True),
    boolean("reached_goal", "the goal was reached", required=True),
    integer("steps_used", "steps used (moves, detections and interruptions cost steps)",
            "steps", required=True),
    integer("falls", f"falls: {FALL}", required=True),
    integer("detections", "sensor uses", required=True),
    integer("interventions", "turns in which the robot intervened", required=True),
    integer("fallbacks", "turns a safe fallback answered instead of the condition's robot "
                         "(steps.fallback says why); such rounds did not get the "
                         "manipulation", required=True),
    number("score", "team reward of the finished round: max_steps plus the steps' rewards",
           "points"),
    moment("started_at", "round started", required=True),
    moment("finished_at", "round finished"),
    number("duration_s", "from start to finish", "s"),
)

STEP_COLUMNS: tuple[Column, ...] = (
    integer("step_id", "the step's id", required=True),
    ROUND_ID,
    PARTICIPANT_ID,
    integer("step_index", "turn number in the round, from 0 (as stored)", required=True),
    integer("turn_number", "turn number in the round, from 1 (as the admin site shows it)",
            required=True),
    integer("seq", "the browser's sequence number for the proposal, from 1", required=True),
    string("human_action", "the participant's proposal", _lower(tuple(
        a.name for a in HumanAction)), required=True),
    string("human_response", "the proposal judged against the previous turn's intervention",
           _lower(tuple(r.name for r in HumanResponse)), required=True),
    string("robot_action", "what the robot did, after the round's rules (an intervention "
                           "they do not allow, as right after an interruption or a "
                           "detection, is no_assist)", _lower(tuple(a.name for a in RobotAction)),
           required=True),
    string("robot_direction", "direction of the robot's move when it took control",
           _lower(tuple(d.name for d in Direction))),
    string("robot_message", "what the robot said", free=True),
    string("explanation", "the robot's explanation, when it gave one", free=True),
    integer("pos_before", "the team's cell before the turn (row * map_cols + column)", CELL,
            required=True),
    integer("pos_after", "the team's cell after the turn (the start cell after a fall)", CELL,
            required=True),
    integer("target_cell", "the cell the proposal aimed at (the move's or the sensor's "
                           "target); empty when it points off the map", CELL),
    string("target_known_as", "what the participant's board showed of target_cell before "
                              "the turn: the goal, a hole, ice known slippery (fallen into or "
                              "sensed), ice known safe (walked on or sensed safe), ice that "
                              "looks slippery to them, ice of unknown state, or off the map",
           TARGET_KNOWN),
    string("known_slippery_before", "what the participant knew before the turn: ice known "
                                    f"slippery (fallen into or sensed); {CELLS}"),
    string("known_safe_before", "ice known safe before the turn (walked on, including the "
                                f"start, or sensed safe); {CELLS}"),
    string("looks_slippery_before", "ice that looked slippery to the participant before the "
                                    "turn but was not yet known (their own view, which can "
                                    f"be wrong); {CELLS}"),
    boolean("fell", f"the turn ended in a fall: {FALL}", required=True),
    number("reward", "the turn's team reward (step, fall and detection costs are negative; "
                     "the goal bonus positive)", "points", required=True),
    integer("steps_after", "steps used after the turn", "steps", required=True),
    boolean("done", "the round ended with this turn", required=True),
    moment("received_at", "proposal received by the server", required=True),
    moment("decided_at", "the turn written, after the robot answered and the answer was "
                         "held to the study's common answer time", required=True),
    number("client_rt_ms", "the participant's reaction time measured in the browser", "ms"),
    number("decision_ms", "the robot's own computation of its answer (in the decision "
                          "worker); not what the participant waited: see response_ms", "ms",
           required=True),
    number("response_ms", "what the participant waited: from the server receiving the "
                          "proposal to the reply being written, including the wait for a "
                          "decision worker and the hold to the common answer time "
                          "(min_decision_time_s); empty for steps stored before it was "
                          "recorded", "ms"),
    integer("n_sims", "planner simulations run; empty for policies without search"),
    string("fallback", "why a safe fallback decided instead of the policy (timeout, crash)",
           free=True),
    number("belief_mean_compliance", "the robot's mean believed compliance over the four "
                                     "intervention types after the turn; empty when the "
                                     "policy has no belief", "probability"),
    *(number(f"belief_compliance_{kind}", f"the robot's mean believed compliance with {kind} "
                                          "after the turn", "probability")
      for kind in INTERVENTIONS),
)
