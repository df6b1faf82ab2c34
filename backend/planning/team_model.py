"""The human-robot team as a generative model for Bayes-POMCP (and its variants).

The augmented state is (world state, the human's pending proposal, compliance counts). A
robot action moves the world by the known rules; the next human action is then sampled from the
counts (Supplementary Algorithm 2, Step): after an intervention the simulated human complies
with the predictive probability of its counts, otherwise it opposes or uses the sensor (equally
likely by default), and the counts record the simulated response. Outside interventions it moves
epsilon-greedily along a shortest path on what it knows. The observation is that next human
action; given the history, the model's world is deterministic, so it keys the tree.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass
from typing import NamedTuple

from backend.domain.actions import RobotAction
from backend.domain.paths import UNREACHABLE
from backend.domain.rules import Game, WorldState

ALL_ROBOT_ACTIONS: tuple[int, ...] = tuple(int(a) for a in RobotAction)
_NO_ASSIST_ONLY: tuple[int, ...] = (int(RobotAction.NO_ASSIST),)
_INTERRUPT_KIND = (False, True, False, True, False)
_OBS_TERMINAL = -1
# how a new leaf is valued: a rollout with uniformly random robot answers (the paper's), a
# rollout in which the robot lets every move through, or a closed-form estimate (no rollout)
ROLLOUTS = ("uniform", "no_assist", "estimate")


class TeamState(NamedTuple):
    world: WorldState
    human: int  # the human's pending proposal (-1 once the round is over)
    counts: tuple[int, ...]  # compliance counts, ``categories`` per intervention type


@dataclass(frozen=True)
class HumanSimConfig:
    """How the planner imagines the human.

    ``learn_compliance`` off means no human model: responses to interventions are a fair coin
    and counts never change (the POMCP ablation). ``random_walk`` replaces the epsilon-greedy
    mover by a uniformly random one (what the original POMCP baseline also did)."""

    epsilon: float = 0.3  # the assumed human's random-move rate (expertise 0.7)
    detect_share: float = 0.5  # share of refusals that use the sensor (two categories)
    learn_compliance: bool = True
    random_walk: bool = False
    categories: int = 2

    def __post_init__(self) -> None:
        if not 0 <= self.epsilon <= 1 or not 0 <= self.detect_share <= 1:
            raise ValueError("epsilon and detect_share must lie in [0, 1]")
        if self.categories not in (2, 3):
            raise ValueError("categories must be 2 or 3")


class TeamModel:
    """``sign`` = -1 turns it into the adversarial model (the negated team reward)."""

    def __init__(self, game: Game, sim: HumanSimConfig | None = None, *, sign: float = 1.0,
                 robot_actions: tuple[int, ...] = ALL_ROBOT_ACTIONS,
                 rollout: str = "uniform") -> None:
        if rollout not in ROLLOUTS:
            raise ValueError(f"rollout must be one of {', '.join(ROLLOUTS)}")
        self.rollout_kind = rollout
        self.game = game
        self.sim = sim or HumanSimConfig()
        self.sign = sign
        self.robot_actions = robot_actions
        lay = game.layout
        self._table = lay.step_table
        self._holes = lay.holes
        self._oracle = game.oracle
        self._greedy_key = -1
        self._greedy: tuple[tuple[int, ...], ...] = ()
        self._moves = tuple(tuple(d for d in range(4) if row[d] >= 0) for row in self._table)

    # --- protocol ------------------------------------------------------------------------
    def actions(self, state: TeamState) -> tuple[int, ...]:
        return _NO_ASSIST_ONLY if state.human >= 4 else self.robot_actions

    def default_action(self, state: TeamState) -> int:
        """Letting the human's move through: what the robot does unless intervening pays."""
        return int(RobotAction.NO_ASSIST)

    def step(self, state: TeamState, action: int,
             rng: random.Random) -> tuple[TeamState, int, float, bool]:
        world, reward = self.game.step(state.world, state.human, action)
        if world.done:
            return TeamState(world, -1, state.counts), _OBS_TERMINAL, self.sign * reward, True
        human, counts = self.sample_human(world, state.counts, rng)
        return TeamState(world, human, counts), human, self.sign * reward, False

    def rollout(self, state: TeamState, rng: random.Random, depth: int, max_depth: int,
                gamma: float) -> float:
        """Value a new leaf: simulate the modelled human with random (or no) robot answers,
        or, with ``rollout="estimate"``, use ``estimate`` instead of simulating."""
        if self.rollout_kind == "estimate":
            return self.estimate(state, depth, max_depth, gamma)
        step = self.game.step
        sample = self.sample_human
        move = self._move
        sign = self.sign
        world, human, counts = state
        options = self.robot_actions if self.rollout_kind == "uniform" else _NO_ASSIST_ONLY
        n_options = len(options)
        total, discount = 0.0, 1.0
        while depth <= max_depth:
            robot = 0 if human >= 4 or n_options == 1 else options[int(rng.random() * n_options)]
            world, reward = step(world, human, robot)
            total += discount * sign * reward
            if world.done:
                break
            if world.prev_robot:
                human, counts = sample(world, counts, rng)
            else:  # no intervention to respond to: a free move (skips a call)
                human = move(world, -1, rng)
            discount *= gamma
            depth += 1
        return total

    def estimate(self, state: TeamState, depth: int, max_depth: int, gamma: float) -> float:
        """A leaf's value without a rollout: the pending human action is carried out (the
        robot lets it through, so a simulated response such as moving back after a
        take-control counts), then the team is assumed to walk the robot's shortest path,
        slowed by the assumed human's random moves (each costs about two more moves): -1 per
        step, plus the goal bonus if it is reached within the search horizon."""
        world = state.world
        value = 0.0
        if state.human >= 0 and depth <= max_depth:
            world, reward = self.game.step(world, state.human, 0)
            value = self.sign * reward
            depth += 1
            if world.done:
                return value
            return value + gamma * self._walk_value(world, depth, max_depth, gamma)
        return self._walk_value(world, depth, max_depth, gamma)

    def _walk_value(self, world: WorldState, depth: int, max_depth: int, gamma: float) -> float:
        game = self.game
        dist = game.oracle.distances(self._holes | game.robot_believed(world))[world.pos]
        params = game.params
        horizon = min(max_depth - depth + 1, params.max_steps - world.steps)
        if horizon <= 0:
            return 0.0
        moves = dist * (1.0 + 2.0 * self.sim.epsilon) if dist < UNREACHABLE else math.inf
        n = min(horizon, math.ceil(moves)) if moves < math.inf else horizon
        value = -(n if gamma == 1 else (1 - gamma**n) / (1 - gamma))
        if moves <= horizon:
            value += gamma ** n * params.kappa
        return self.sign * value

    # --- the imagined human --------------------------------------------------------------
    def sample_human(self, world: WorldState, counts: tuple[int, ...],
                     rng: random.Random) -> tuple[int, tuple[int, ...]]:
        """The next human action after ``world`` (which records the robot's last answer) and
        the counts updated with the simulated response."""
        robot = world.prev_robot
        if robot == 0 or world.prev_human < 0:
            return self._move(world, -1, rng), counts
        sim = self.sim
        k = sim.categories
        base = (robot - 1) * k
        if sim.learn_compliance:
            complied, refused = counts[base], counts[base + 1]
            if k == 2:
                category = 0 if rng.random() * (complied + refused) < complied else 1
            else:
                u = rng.random() * (complied + refused + counts[base + 2])
                category = 0 if u < complied else (1 if u < complied + refused else 2)
        else:  # no human model: a fair coin between complying and refusing
            category = 0 if rng.random() < 0.5 else 1
        # opposing = repeating the stopped move, or moving straight back after a take-control
        opposing = world.prev_human if _INTERRUPT_KIND[robot] else (world.prev_robot_dir + 2) % 4
        if self._table[world.pos][opposing] < 0:
            category = 0  # e.g. the robot's move ended in a fall: there is no way back
        if category == 0:
            action = self._move(world, opposing, rng)
        else:
            detect = category == 2 or (category == 1 and (k == 2 or not sim.learn_compliance)
                                       and rng.random() < sim.detect_share)
            action = opposing
            if detect and self.game.can_detect(world):
                direction = world.prev_human & 3
                if self._table[world.pos][direction] >= 0:
                    action = 4 + direction
        if sim.learn_compliance:
            # the response as the rules will classify it (a detection is its own category)
            if action >= 4:
                category = 2 if k == 3 else 1
            elif action == opposing:
                category = 1
            else:
                category = 0
            i = base + category
            counts = (*counts[:i], counts[i] + 1, *counts[i + 1:])
        return action, counts

    def _move(self, world: WorldState, exclude: int, rng: random.Random) -> int:
        pos = world.pos
        sim = self.sim
        if not sim.random_walk and rng.random() >= sim.epsilon:
            blocked = self._holes | self.game.human_believed(world)
            if blocked != self._greedy_key:  # knowledge rarely changes within a search
                self._greedy_key = blocked
                self._greedy = self._oracle.best_table(blocked)
            best = self._greedy[pos]
            if exclude >= 0 and exclude in best:
                best = tuple(d for d in best if d != exclude)
            if best:
                return best[0] if len(best) == 1 else best[int(rng.random() * len(best))]
            if exclude < 0:  # no path on its knowledge: wander
                options = self._moves[pos]
                return options[int(rng.random() * len(options))]
            return self._ranked_move(world, exclude, rng)
        options = self._moves[pos]
        if exclude >= 0 and exclude in options and len(options) > 1:
            options = tuple(d for d in options if d != exclude)
        return options[int(rng.random() * len(options))]

    def _ranked_move(self, world: WorldState, exclude: int, rng: random.Random) -> int:
        """The best move other than ``exclude`` (the greedy move itself was excluded)."""
        options = self._moves[world.pos]
        if len(options) > 1:
            options = tuple(d for d in options if d != exclude)
        dist = self._oracle.distances(self._holes | self.game.human_believed(world))
        row = self._table[world.pos]
        best = min(dist[row[d]] for d in options)
        chosen = [d for d in options if dist[row[d]] == best]
        return chosen[0] if len(chosen) == 1 else chosen[int(rng.random() * len(chosen))]
