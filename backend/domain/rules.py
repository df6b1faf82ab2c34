"""The rules of mixed-initiative Frozen Lake: one immutable state and a transition function.

A turn: the human proposes an action, the robot answers, the world moves. What a turn costs
(its "steps", the unit of the paper's Equation 3):

* a move that is carried out (by the human under no-assist, or by the robot under take-control)
  costs 1 step, also when it ends in a fall;
* an interruption costs ``interruption_steps`` (default 1): the turn passes, the team stays;
* a detection costs ``detection_steps`` (default 2, as in the paper's user study) and also
  ``rho`` points; it is only allowed while enough steps and sensor uses remain.

The per-turn reward is ``-cost - alpha*fell - rho*detected + kappa*reached_goal``, so a round's
score ``max_steps + sum(turn rewards)`` equals Equation 3 exactly. The round ends at the goal or
when ``max_steps`` steps are used. The robot never intervenes on a detection (the rules treat any
answer to one as no-assist), and a take-control move that equals the human's move is no-assist.

The paper's intervention rules (the original implementation forced them on its planner, and the
heuristic obeys them by design) are round parameters, on by default: the robot cannot intervene
right after an interruption (the team did not move) nor right after a detection; an intervention
then is carried out as no-assist. So no robot can stop a persistent human twice in a row.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

from backend.domain.actions import HumanAction
from backend.domain.errors import DomainError, IllegalActionError
from backend.domain.grid import Direction, GridMap, Layout
from backend.domain.paths import UNREACHABLE, DistanceOracle

_TAKE_CONTROL = (False, False, True, False, True)  # indexed by RobotAction
_INTERRUPT = (False, True, False, True, False)


@dataclass(frozen=True)
class RoundParams:
    """Reward and budget parameters of one round (paper defaults: 80, 10, 2, 30)."""

    max_steps: int = 80
    alpha: float = 10.0
    rho: float = 2.0
    kappa: float = 30.0
    detection_steps: int = 2
    interruption_steps: int = 1
    sensor_limit: int | None = None  # None = unlimited uses per round
    # the paper's intervention rules: no intervention on the turn after an interruption (the
    # team did not move) or after a detection
    cede_after_interruption: bool = True
    cede_after_detection: bool = True
    # when the robot believes the goal cut off, its take-control way crosses as few cells it
    # believes slippery as it can (False: the earlier way, which ignored those beliefs)
    cut_off_crosses_fewest: bool = True

    def __post_init__(self) -> None:
        if self.max_steps < 1:
            raise DomainError("max_steps must be at least 1")
        if min(self.alpha, self.rho, self.kappa) < 0:
            raise DomainError("alpha, rho and kappa must not be negative")
        if self.detection_steps < 0 or self.interruption_steps < 0:
            raise DomainError("detection_steps and interruption_steps must not be negative")
        if self.sensor_limit is not None and self.sensor_limit < 0:
            raise DomainError("sensor_limit must be None (unlimited) or at least 0")


class WorldState(NamedTuple):
    """Everything that changes during a round. Cell sets are bitmasks.

    ``human_seen``/``robot_seen`` are the cells each agent has observed (what it made of them
    follows from its perception); ``revealed`` cells have their truth known to both.
    ``prev_*`` describe the previous turn, which the next human response is judged against.
    """

    pos: int
    steps: int
    falls: int
    detections: int
    human_seen: int
    robot_seen: int
    revealed: int
    visited: int
    done: bool
    reached_goal: bool
    prev_human: int  # previous human action, -1 before the first turn
    prev_robot: int  # previous effective RobotAction
    prev_robot_dir: int  # direction of the robot's take-control move, -1 otherwise
    prev_fell: bool


class RewardParts(NamedTuple):
    steps: float
    fall: float
    detection: float
    goal: float

    @property
    def total(self) -> float:
        return self.steps + self.fall + self.detection + self.goal


class Game:
    """Rules for one map and parameter set. The map's ``slippery`` set is the truth the rules
    apply; a planner that must not know the truth builds a Game over a map of its beliefs.
    A Game keeps small look-up caches, so each thread or process uses its own."""

    def __init__(self, grid: GridMap, params: RoundParams | None = None, *,
                 oracle: DistanceOracle | None = None) -> None:
        """``oracle`` shares one distance cache between Games on the same layout (a planner
        keeps many sampled worlds of one map)."""
        self.grid = grid
        self.layout: Layout = grid.layout
        self.params = params or RoundParams()
        if oracle is not None and not oracle.serves(self.layout):
            raise DomainError("the shared distance oracle belongs to another layout")
        self.oracle = oracle if oracle is not None else DistanceOracle(self.layout)
        self._slippery = grid.slippery
        self._h_perc = grid.human_perceived_slippery
        self._r_perc = grid.robot_perceived_slippery
        self._danger = self.layout.holes | grid.slippery
        self._step_table = self.layout.step_table
        self._around = self.layout.around
        self._robot_key = -1
        # parameters as plain attributes: the planner's hot path reads them millions of times
        p = self.params
        self._max_steps, self._detection_steps = p.max_steps, p.detection_steps
        self._interruption_steps = p.interruption_steps
        self._alpha, self._rho, self._kappa = p.alpha, p.rho, p.kappa
        self._start, self._goal = self.layout.start, self.layout.goal
        self._robot_dist: tuple[int, ...] = ()
        self._cede_interrupt = p.cede_after_interruption
        self._cede_detect = p.cede_after_detection
        self._crosses_fewest = p.cut_off_crosses_fewest

    # --- state ---------------------------------------------------------------------------
    def initial_state(self) -> WorldState:
        start = self.layout.start
        seen = self._around[start]
        return WorldState(start, 0, 0, 0, seen, seen, 1 << start, 1 << start,
                          False, False, -1, 0, -1, False)

    def human_believed(self, s: WorldState) -> int:
        """Cells the human believes slippery: its (possibly wrong) view of observed cells,
        corrected wherever the truth has been revealed."""
        return (s.human_seen & ~s.revealed & self._h_perc) | (s.revealed & self._slippery)

    def robot_believed(self, s: WorldState) -> int:
        return (s.robot_seen & ~s.revealed & self._r_perc) | (s.revealed & self._slippery)

    def sensor_left(self, s: WorldState) -> int | None:
        limit = self.params.sensor_limit
        return None if limit is None else max(0, limit - s.detections)

    def score(self, s: WorldState) -> float:
        """Equation 3 for the round so far."""
        p = self.params
        return (p.max_steps - s.steps - p.alpha * s.falls - p.rho * s.detections
                + (p.kappa if s.reached_goal else 0.0))

    # --- legality ------------------------------------------------------------------------
    def legal_human_actions(self, s: WorldState) -> tuple[HumanAction, ...]:
        if s.done:
            return ()
        row = self._step_table[s.pos]
        moves = [HumanAction(d) for d in range(4) if row[d] >= 0]
        if self.can_detect(s):
            moves += [HumanAction(4 + d) for d in range(4) if row[d] >= 0]
        return tuple(moves)

    def can_detect(self, s: WorldState) -> bool:
        p = self.params
        if p.sensor_limit is not None and s.detections >= p.sensor_limit:
            return False
        return p.max_steps - s.steps >= p.detection_steps

    def check_human_action(self, s: WorldState, action: int) -> HumanAction:
        """Validate a proposed action; raise IllegalActionError with the reason if it is not
        allowed now."""
        if s.done:
            raise IllegalActionError("the round is over")
        try:
            act = HumanAction(action)
        except ValueError:
            raise IllegalActionError(f"unknown action code {action!r}") from None
        if self._step_table[s.pos][act.direction] < 0:
            raise IllegalActionError(f"cannot {act.label}: that leaves the map")
        if act.is_detect and not self.can_detect(s):
            p = self.params
            if p.sensor_limit is not None and s.detections >= p.sensor_limit:
                raise IllegalActionError("no sensor uses are left this round")
            raise IllegalActionError("not enough steps are left to use the sensor")
        return act

    def can_intervene(self, s: WorldState) -> bool:
        """Whether an intervention on the next proposed move would take effect (the paper's
        rules: not right after an interruption, nor right after a detection)."""
        if self._cede_interrupt and _INTERRUPT[s.prev_robot]:
            return False
        return not (self._cede_detect and s.prev_human >= 4)

    # --- the robot's own move ------------------------------------------------------------
    def robot_direction(self, s: WorldState) -> Direction:
        """The robot's take-control move: one step along its shortest path on its own map,
        avoiding holes and cells it believes slippery (ties: the first in Direction order).
        If it believes the goal unreachable it avoids the holes and the cells known to be
        slippery (a fall or the sensor showed them), and crosses as few of the cells it only
        believes slippery as it can (the shortest such way): that way exists on every valid
        map, the robot never walks into a cell it has seen the team fall into, and it does not
        walk through several cells it reads as slippery where one would do."""
        return Direction(self._robot_dir(s))

    def robot_distances(self, s: WorldState) -> tuple[int, ...]:
        """The robot's goal distances on its own map (or, where it believes the goal cut off,
        avoiding only holes and cells known to be slippery): what its moves follow."""
        holes = self.layout.holes
        known = s.revealed & self._slippery
        blocked = holes | (s.robot_seen & ~s.revealed & self._r_perc) | known
        if blocked != self._robot_key:  # the robot's knowledge rarely changes within a search
            self._robot_key = blocked
            self._robot_dist = self.oracle.distances(blocked)
        dist = self._robot_dist
        if dist[s.pos] >= UNREACHABLE:
            dist = (self.oracle.distances_crossing_fewest(holes | known, blocked)
                    if self._crosses_fewest else self.oracle.distances(holes | known))
            if dist[s.pos] >= UNREACHABLE:  # only in a world the rules were not given as
                dist = self.oracle.distances(holes)  # true (a planner's belief map)
        return dist

    def _robot_dir(self, s: WorldState) -> int:
        dist = self.robot_distances(s)
        row = self._step_table[s.pos]
        best, direction = UNREACHABLE, -1
        for d in range(4):
            nxt = row[d]
            if nxt >= 0 and dist[nxt] < best:
                best, direction = dist[nxt], d
        if direction < 0:  # only on a map whose goal is cut off by holes
            raise DomainError(f"{self.layout.name}: the goal cannot be reached from {s.pos}")
        return direction

    # --- transition ----------------------------------------------------------------------
    def step(self, s: WorldState, human: int, robot: int) -> tuple[WorldState, float]:
        """Apply one turn without validation (callers pass legal actions): the planner's hot
        path. Returns the next state and the turn's reward. The state records the robot's
        answer after its normalisations: detections are never intervened on, nor is the move
        after an interruption or a detection (when the round's rules say so), and a
        take-control that makes the human's own move is no-assist."""
        robot_dir = -1
        if human >= 4:
            robot = 0
        elif robot and ((self._cede_interrupt and _INTERRUPT[s.prev_robot])
                        or (self._cede_detect and s.prev_human >= 4)):
            robot = 0  # the paper's rules: the robot cedes to the human this turn
        elif _TAKE_CONTROL[robot]:
            robot_dir = self._robot_dir(s)
            if robot_dir == human:
                robot, robot_dir = 0, -1
        pos, steps, falls, detections = s[0], s[1], s[2], s[3]
        revealed, visited = s.revealed, s.visited
        fell = reached = False
        reward = 0.0
        if human >= 4:  # detection: reveal the target cell to both
            cost = self._detection_steps
            detections += 1
            revealed |= 1 << self._step_table[pos][human - 4]
            reward -= self._rho
        elif _INTERRUPT[robot]:
            cost = self._interruption_steps
        else:
            cost = 1
            target = self._step_table[pos][robot_dir if robot_dir >= 0 else human]
            bit = 1 << target
            if self._danger & bit:
                fell = True
                falls += 1
                revealed |= bit
                pos = self._start
                reward -= self._alpha
            else:
                pos = target
                revealed |= bit
                visited |= bit
                if target == self._goal:
                    reached = True
                    reward += self._kappa
        left = self._max_steps - steps
        if cost >= left:  # the last turn of the round: it cannot use more than what is left
            cost = left
            done = True
        else:
            done = reached
        around = self._around[pos]
        return (
            WorldState(pos, steps + cost, falls, detections, s.human_seen | around,
                       s.robot_seen | around, revealed, visited, done, reached,
                       human, robot, robot_dir, fell),
            reward - cost,
        )

    def reward_parts(self, before: WorldState, after: WorldState) -> RewardParts:
        """Split one turn's reward into the terms of Equation 3."""
        p = self.params
        return RewardParts(
            steps=-float(after.steps - before.steps),
            fall=-p.alpha * (after.falls - before.falls),
            detection=-p.rho * (after.detections - before.detections),
            goal=p.kappa if after.reached_goal and not before.reached_goal else 0.0,
        )
