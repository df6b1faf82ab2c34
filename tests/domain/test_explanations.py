"""Explanations a participant can believe: true on the robot's knowledge, in step with the move
the robot makes, and never against what the participant's board shows as known. Checked on
hand-made maps and over seeded turns on every shipped map."""

from __future__ import annotations

from collections import Counter

import pytest

from backend.domain import (
    UNREACHABLE,
    Direction,
    Game,
    HumanAction,
    InterventionKind,
    OwnMove,
    Reason,
    RobotAction,
    human_view,
    resolve_turn,
)
from backend.domain.rules import WorldState
from tests.domain.seeded_turns import SeededTurn, cut_off_turns, seeded_turns
from tests.gridmaker import make_grid

UP, RIGHT, DOWN, LEFT = (HumanAction.move(d) for d in Direction)
WHERE = {Direction.UP: "the cell above you", Direction.RIGHT: "the cell to your right",
         Direction.DOWN: "the cell below you", Direction.LEFT: "the cell to your left"}
NO_WAY = "I can't see a safe way to the goal, so I'm taking the least risky way I can see"
SHORTER = "I know a shorter way to the goal than moving"


def crossing(direction: Direction) -> str:
    return f"moving {direction.label} takes us onto ice I think is slippery"


def thinks_safe(direction: Direction) -> str:
    return f"I think moving {direction.label} is safe."


def everything_seen(game: Game) -> WorldState:
    full = (1 << game.layout.size) - 1
    return game.initial_state()._replace(robot_seen=full, human_seen=full)


# --- hand-made maps ------------------------------------------------------------------------
# Both ways to the goal cross slippery cells (right: two, down: one); a robot that sees the
# whole map believes the goal cut off.
CUT_OFF = ["BSSF", "FHHF", "FHHF", "FHHG", "SFFF"]


def test_an_interruption_with_no_safe_way_does_not_claim_a_shorter_one() -> None:
    game = Game(make_grid(CUT_OFF))
    state = everything_seen(game)._replace(pos=4, visited=1 | 1 << 4, revealed=1 | 1 << 4)
    out = resolve_turn(game, state, int(UP), int(RobotAction.INTERRUPT_EXPLAIN))
    assert out.message.reason is Reason.OTHER  # before: "a shorter way", which it has not
    assert out.message.explanation == "I think another move is better for the team here."


def test_a_take_control_across_believed_ice_says_so() -> None:
    game = Game(make_grid(CUT_OFF))
    state = everything_seen(game)._replace(pos=12, visited=1 | 1 << 4 | 1 << 8 | 1 << 12,
                                           revealed=1 | 1 << 4 | 1 << 8 | 1 << 12)
    assert game.robot_direction(state) is Direction.DOWN  # onto the slippery cell 16
    out = resolve_turn(game, state, int(UP), int(RobotAction.TAKE_CONTROL_EXPLAIN))
    assert out.message.own_move is OwnMove.CROSSING and out.message.said_risky
    assert out.message.explanation == (
        f"{NO_WAY}, even though moving down takes us onto ice I think is slippery.")
    # the human's move into believed ice, and the robot's own risky move: both are said
    start = everything_seen(game)
    out = resolve_turn(game, start, int(RIGHT), int(RobotAction.TAKE_CONTROL_EXPLAIN))
    assert out.robot_direction is Direction.DOWN and out.message.own_move is OwnMove.NO_SAFE_WAY
    assert out.message.explanation == (
        f"I think the cell to your right is slippery. {NO_WAY}.")


def test_the_last_step_before_the_crossing_names_the_crossing() -> None:
    game = Game(make_grid(CUT_OFF))
    state = everything_seen(game)._replace(pos=12, visited=1 | 1 << 4 | 1 << 8 | 1 << 12,
                                           revealed=1 | 1 << 4 | 1 << 8 | 1 << 12)
    right_into_hole = resolve_turn(game, state, int(RIGHT), int(RobotAction.TAKE_CONTROL_EXPLAIN))
    assert right_into_hole.message.explanation == (
        "Moving right would take us into a hole. "
        f"{NO_WAY}, even though moving down takes us onto ice I think is slippery.")


def test_both_moves_risky_the_robot_says_why_it_takes_its_own() -> None:
    # the robot misreads the safe cell right of the start as slippery; below it is slippery:
    # each way to the goal crosses one cell the robot believes slippery
    game = Game(make_grid(["BFF", "SHF", "FFG"], robot_errors=[(0, 1)]))
    state = everything_seen(game)
    out = resolve_turn(game, state, int(DOWN), int(RobotAction.TAKE_CONTROL_EXPLAIN))
    assert out.robot_direction is Direction.RIGHT and not out.fell
    assert out.message.reason is Reason.SLIPPERY and out.message.own_move is OwnMove.CROSSING
    assert out.message.explanation == (
        f"I think the cell below you is slippery. {NO_WAY}, even though moving right takes us"
        " onto ice I think is slippery.")


#  B F F
#  F H F
#  F F G
OPEN = ["BFF", "FHF", "FFG"]


def test_a_take_control_onto_ice_the_participant_sees_cracked_says_the_robot_thinks_it_safe(
) -> None:
    # the participant wrongly sees cracks on the cell right of the start; the robot does not
    game = Game(make_grid(OPEN, human_errors=[(0, 1)]))
    state = game.initial_state()
    assert game.human_believed(state) >> 1 & 1 and not game.robot_believed(state) >> 1 & 1
    out = resolve_turn(game, state, int(DOWN), int(RobotAction.TAKE_CONTROL_EXPLAIN))
    assert out.robot_direction is Direction.RIGHT and out.message.reason is Reason.OTHER
    assert out.message.explanation == (
        "I think another move is better for the team here. I think moving right is safe.")
    # with nothing cracked on the participant's board, the reason stands alone
    plain = Game(make_grid(OPEN))
    out = resolve_turn(plain, plain.initial_state(), int(DOWN),
                       int(RobotAction.TAKE_CONTROL_EXPLAIN))
    assert out.message.own_move is None
    assert out.message.explanation == "I think another move is better for the team here."


def test_a_shorter_way_is_said_only_when_the_robot_has_one() -> None:
    game = Game(make_grid(OPEN))
    state, _ = game.step(game.initial_state(), int(RIGHT), int(RobotAction.NO_ASSIST))
    out = resolve_turn(game, state, int(LEFT), int(RobotAction.TAKE_CONTROL_EXPLAIN))
    assert out.robot_direction is Direction.RIGHT and out.message.reason is Reason.LONGER_PATH
    assert out.message.explanation == "I know a shorter way to the goal than moving left."
    plain = resolve_turn(game, state, int(LEFT), int(RobotAction.TAKE_CONTROL))
    assert plain.message.explanation is None


# --- over the shipped maps -----------------------------------------------------------------
def check_turn(turn: SeededTurn) -> list[str]:
    """What is wrong with one turn's explanation (nothing, for a good one)."""
    game, out = turn.game, turn.outcome
    message, s, act = out.message, out.before, out.human_action
    kind = out.effective_robot_action.kind
    if kind is InterventionKind.NONE:
        return [] if message.explanation is None else ["an explanation without intervention"]
    lay, problems = game.layout, []
    believed = game.robot_believed(s)
    safe = game.oracle.distances(lay.holes | believed)
    has_way = safe[s.pos] < UNREACHABLE
    target = lay.step_table[s.pos][act.direction]
    view = human_view(game, s)
    known_safe = view.visited | view.checked_safe
    # the reason, on the robot's knowledge
    if (message.reason is Reason.HOLE) != bool(lay.holes >> target & 1):
        problems.append("hole")
    if message.reason is Reason.SLIPPERY and not believed >> target & 1:
        problems.append("slippery, but the robot does not believe it")
    if message.reason is Reason.LONGER_PATH and not (
            has_way and min(safe[n] for n in lay.neighbours(s.pos)) < safe[target]):
        problems.append("a shorter way the robot's map does not have")
    if not out.effective_robot_action.explains:
        return [*problems, "unasked explanation"] if message.explanation else problems
    text = message.explanation or ""
    if not text:
        problems.append("no explanation")
    if f"I think {WHERE[act.direction]} is slippery" in text and (
            not believed >> target & 1 or known_safe >> target & 1):
        problems.append("calls the proposed cell slippery")
    if kind is InterventionKind.INTERRUPT:
        if message.own_move is not None or NO_WAY in text:
            problems.append("an interruption talks about a move it did not make")
        if SHORTER in text and not has_way:
            problems.append("a shorter way with no safe way")
        return problems
    # a take-control: the text agrees with the robot's own move
    assert out.robot_direction is not None
    moved = lay.step_table[s.pos][out.robot_direction]
    risky = bool(believed >> moved & 1)
    if risky != (crossing(out.robot_direction) in text):
        problems.append("the risky move is not said, or a safe one is called risky")
    if (NO_WAY in text) != (not has_way):
        problems.append("no safe way said wrongly")
    if SHORTER in text and (risky or not safe[moved] < safe[target]):
        problems.append("a shorter way the move does not take")
    if thinks_safe(out.robot_direction) in text and (risky or view.known_slippery >> moved & 1):
        problems.append("calls a cell safe that the robot or the board knows slippery")
    if view.known_slippery >> moved & 1 or lay.holes >> moved & 1:
        problems.append("moves into a hole or onto known slippery ice")
    return problems


def test_every_explanation_is_true_and_agrees_with_the_move_on_the_shipped_maps() -> None:
    bad: list[str] = []
    cases: Counter[str] = Counter()
    for turn in seeded_turns():
        out = turn.outcome
        for problem in check_turn(turn):
            bad.append(f"{turn.game.layout.name} pos {out.pos_before} {out.human_action.label}"
                       f" / {out.effective_robot_action.name}: {problem}: "
                       f"{out.message.explanation!r}")
        if out.effective_robot_action.explains:
            cases[f"{out.effective_robot_action.kind.name} {out.message.reason}"] += 1
            cases[f"own {out.message.own_move}"] += 1
    assert bad == []
    # the walks reach every kind of explanation, so each rule above is exercised
    for reason in Reason:
        assert cases[f"INTERRUPT {reason}"] > 0 and cases[f"TAKE_CONTROL {reason}"] > 0
    for own in OwnMove:
        assert cases[f"own {own}"] > 0, cases


def test_where_the_goal_looks_cut_off_every_answer_is_worded_truly() -> None:
    turns = cut_off_turns()
    bad = [f"{t.game.layout.name} pos {t.outcome.pos_before} {t.outcome.human_action.label} / "
           f"{t.outcome.effective_robot_action.name}: {problem}"
           for t in turns for problem in check_turn(t)]
    assert bad == []
    told = Counter(t.outcome.message.own_move for t in turns
                   if t.outcome.effective_robot_action is RobotAction.TAKE_CONTROL_EXPLAIN)
    assert told[OwnMove.CROSSING] > 50 and told[OwnMove.NO_SAFE_WAY] > 50
    # no "shorter way" anywhere: the robot has no safe way at all
    assert not any(t.outcome.message.reason is Reason.LONGER_PATH for t in turns)


@pytest.mark.parametrize("robot", [RobotAction.TAKE_CONTROL, RobotAction.INTERRUPT])
def test_without_explanations_nothing_is_explained(robot: RobotAction) -> None:
    explained = [t.outcome for t in seeded_turns()
                 if t.outcome.effective_robot_action is robot and t.outcome.message.explanation]
    assert explained == []
