"""The human-robot team as a generative model for Bayes-POMCP (and its variants).

The augmented state is (world state, the human's pending proposal, compliance counts, the
world's map). The map is one complete world (truth and both agents' perception errors), drawn
by the policy from the robot's belief about the map (``backend.planning.worlds``), so falls,
sensor readings and what each agent sees on the way happen as that world says; the model's own
``game`` is the default world for states that name none. A robot action moves the world by the
rules; the next human action is then sampled from the counts (Supplementary Algorithm 2,
Step): after an intervention the simulated human complies with the predictive probability of
its counts, otherwise it opposes or uses the sensor (equally likely by default), and the counts
record the simulated response. Outside interventions it moves epsilon-greedily along a shortest
path on what it believes in that world. The observation is what the robot learns from a turn:
the next human action, whether the team fell, and the robot's readings of the cells around the
team (``observation`` packs them into one int), so the tree filters worlds by what happens.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass
from typing import NamedTuple

from backend.domain.actions import RobotAction
from backend.domain.paths import UNREACHABLE
from backend.domain.rules import Game, WorldState
from backend.planning.walks import RobotWalker
from backend.planning.worlds import MapPrior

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
    game: Game | None = None  # the sampled world's rules; None: the model's own game


def observation(game: Game, world: WorldState, human: int) -> int:
    """What the robot observes after a turn, as one int: the human's next action, whether the
    team fell, and the robot's readings of the cells around the team."""
    readings = game.robot_believed(world) & game.layout.around[world.pos]
    return pack_observation(readings, world.prev_fell, human)


def off_robot_path(game: Game, world: WorldState, human: int) -> bool:
    """Whether a steering robot takes control of the proposed move: a move (not a sensor
    check) that does not bring the team closer to the goal on the robot's map (a hole or a
    cell it believes slippery never does), when the rules let it intervene. Equally short
    alternatives go through: the robot does not overrule a move as good as its own."""
    if not 0 <= human < 4 or not game.can_intervene(world):
        return False
    dist = game.robot_distances(world)
    target = game.layout.step_table[world.pos][human]
    return dist[target] >= dist[world.pos]


def pack_observation(readings: int, fell: bool, human: int) -> int:
    return (readings << 5) | (16 if fell else 0) | (human + 1)


def observed_human(obs: int) -> int:
    """The human action an observation records (-1: none, the round ended)."""
    return -1 if obs < 0 else (obs & 15) - 1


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
    # a random move avoids holes and cells the human believes slippery when another exists
    # (no one walks into what they can see on purpose); False: any legal move
    safe_random_moves: bool = True

    def __post_init__(self) -> None:
        if not 0 <= self.epsilon <= 1 or not 0 <= self.detect_share <= 1:
            raise ValueError("epsilon and detect_share must lie in [0, 1]")
        if self.categories not in (2, 3):
            raise ValueError("categories must be 2 or 3")


class TeamModel:
    """``sign`` = -1 turns it into the adversarial model (the negated team reward)."""

    def __init__(self, game: Game, sim: HumanSimConfig | None = None, *, sign: float = 1.0,
                 robot_actions: tuple[int, ...] = ALL_ROBOT_ACTIONS,
                 rollout: str = "uniform", map_prior: MapPrior | None = None,
                 leaf_worlds: tuple[Game, ...] = ()) -> None:
        """``map_prior`` (set when states carry worlds sampled from the robot's belief) makes
        leaf walks take the expectation over that belief instead of one sampled world."""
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
        self._choice_cache: dict[tuple[int, int, int, int],
                                 tuple[bool, tuple[int, ...], tuple[int, ...]]] = {}
        self._moves = tuple(tuple(d for d in range(4) if row[d] >= 0) for row in self._table)
        self._walker = RobotWalker(game.oracle, map_prior)
        # set: a leaf's walk is valued exactly in each of these worlds and averaged (the
        # posterior mean of the walk), instead of in its own world or by marginals
        self._leaf_worlds = leaf_worlds
        # the steering answer: take control, with an explanation when the robot may give one
        steer = [a for a in (int(RobotAction.TAKE_CONTROL_EXPLAIN), int(RobotAction.TAKE_CONTROL))
                 if a in robot_actions]
        self._steer = steer[0] if steer else int(RobotAction.NO_ASSIST)

    # --- protocol ------------------------------------------------------------------------
    def actions(self, state: TeamState) -> tuple[int, ...]:
        if state.human >= 4 or not (state.game or self.game).can_intervene(state.world):
            return _NO_ASSIST_ONLY  # the rules carry out any answer as no-assist
        return self.robot_actions

    def default_action(self, state: TeamState) -> int:
        """The answer the search's prior prefers: the steering robot of the leaf values
        (take control, explaining when it may, when the proposed move brings the
        team no closer to the goal on the robot's map; otherwise let it through). The
        adversarial model's default is letting every move through."""
        game = state.game or self.game
        human = state.human
        if (self.sign > 0 and self._steer != int(RobotAction.NO_ASSIST)
                and off_robot_path(game, state.world, human)):
            return self._steer
        return int(RobotAction.NO_ASSIST)

    def preferred_actions(self, state: TeamState) -> tuple[int, ...]:
        """The search's prior (``PlannerConfig.preferred_visits``): the default answer."""
        return (self.default_action(state),)

    def step(self, state: TeamState, action: int,
             rng: random.Random) -> tuple[TeamState, int, float, bool]:
        game = state.game or self.game
        world, reward = game.step(state.world, state.human, action)
        if world.done:
            return (TeamState(world, -1, state.counts, state.game), _OBS_TERMINAL,
                    self.sign * reward, True)
        human, counts = self.sample_human(world, state.counts, rng, game)
        return (TeamState(world, human, counts, state.game), observation(game, world, human),
                self.sign * reward, False)

    def rollout(self, state: TeamState, rng: random.Random, depth: int, max_depth: int,
                gamma: float) -> float:
        """Value a new leaf: simulate the modelled human with random (or no) robot answers,
        or, with ``rollout="estimate"``, use ``estimate`` instead of simulating."""
        if self.rollout_kind == "estimate":
            return self.estimate(state, depth, max_depth, gamma)
        game = state.game or self.game
        step = game.step
        sample = self.sample_human
        move = self._move
        sign = self.sign
        world, human, counts = state.world, state.human, state.counts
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
                human, counts = sample(world, counts, rng, game)
            else:  # no intervention to respond to: a free move (skips a call)
                human = move(world, -1, rng, game)
            discount *= gamma
            depth += 1
        return total

    def estimate(self, state: TeamState, depth: int, max_depth: int, gamma: float) -> float:
        """A leaf's value without a rollout, on the state's world, under a steering robot: the
        pending human action is answered as that robot would (``off_robot_path``: it takes
        control when the move brings the team no closer and the rules let it, otherwise it goes
        through, so a fall, or a persistent human's repeat after an interruption, counts),
        then the robot steers along its shortest path on its own beliefs, reading the cells
        around it as it goes and falling wherever that world is slippery (each fall costs
        ``alpha``, restarts the walk at the start and teaches the robot the cell): -1 per
        step, plus the goal bonus if the goal is reached within the round's remaining steps.
        The walk is valued to the end of the round, not to the search horizon, so the
        distance to the goal shapes every leaf."""
        game = state.game or self.game
        world, human = state.world, state.human
        if human < 0 or depth > max_depth:
            return self._walk_value(game, world, gamma)
        robot = int(RobotAction.TAKE_CONTROL) if off_robot_path(game, world, human) else 0
        world, reward = game.step(world, human, robot)
        value = self.sign * reward
        if world.done:
            return value
        return value + gamma * self._walk_value(game, world, gamma)

    def _walk_value(self, game: Game, world: WorldState, gamma: float) -> float:
        if self._leaf_worlds:
            worlds = self._leaf_worlds
            return sum(self._one_walk(g, world, gamma) for g in worlds) / len(worlds)
        return self._one_walk(game, world, gamma)

    def _one_walk(self, game: Game, world: WorldState, gamma: float) -> float:
        params = game.params
        left = params.max_steps - world.steps
        if left <= 0:
            return 0.0
        moves, falls = self._walker.walk(game, world)
        n = left if moves > left else math.ceil(moves)
        value = -(n if gamma == 1 else (1 - gamma**n) / (1 - gamma)) - params.alpha * falls
        if moves <= left:
            value += gamma ** n * params.kappa
        return self.sign * value

    # --- the imagined human --------------------------------------------------------------
    def sample_human(self, world: WorldState, counts: tuple[int, ...], rng: random.Random,
                     game: Game | None = None) -> tuple[int, tuple[int, ...]]:
        """The next human action after ``world`` (which records the robot's last answer) and
        the counts updated with the simulated response, in ``game``'s world."""
        game = game or self.game
        robot = world.prev_robot
        if robot == 0 or world.prev_human < 0:
            return self._move(world, -1, rng, game), counts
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
            action = self._move(world, opposing, rng, game)
        else:
            detect = category == 2 or (category == 1 and (k == 2 or not sim.learn_compliance)
                                       and rng.random() < sim.detect_share)
            action = opposing
            if detect and game.can_detect(world):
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

    def proposal_likelihood(self, world: WorldState, human: int,
                            game: Game | None = None) -> float:
        """How likely the imagined human in ``game``'s world is to propose ``human`` now, up
        to factors that are the same in every world (a refusal or a sensor check says nothing
        about the map): the robot reads what the human knows from what it chooses. Exactly
        the probability ``_move`` draws with, so the weights and the simulations agree."""
        if human >= 4:
            return 1.0
        exclude = -1
        if world.prev_robot and world.prev_human >= 0:
            opposing = world.prev_human if _INTERRUPT_KIND[world.prev_robot] else (
                (world.prev_robot_dir + 2) % 4)
            if human == opposing:
                return 1.0
            exclude = opposing
        goes_on, wander, greedy = self._choices(world, exclude, game or self.game)
        if goes_on:
            return 1.0 if human == exclude else 0.0
        eps = self.sim.epsilon if not self.sim.random_walk else 1.0
        p = eps / len(wander) if human in wander else 0.0
        if human in greedy:
            p += (1.0 - eps) / len(greedy)
        return p

    def _move(self, world: WorldState, exclude: int, rng: random.Random,
              game: Game | None = None) -> int:
        """The imagined human's move (``exclude``: the move it was told not to make), drawn as
        the simulated humans of ``backend.humans.planner`` choose: with probability epsilon a
        random move that avoids what it sees as dangerous, else a shortest-path move on its
        own map, or, where its map shows no way, the way that crosses the fewest cells it
        believes slippery."""
        goes_on, wander, greedy = self._choices(world, exclude, game or self.game)
        if goes_on:
            return exclude
        options = wander if (self.sim.random_walk or rng.random() < self.sim.epsilon) else greedy
        return options[0] if len(options) == 1 else options[int(rng.random() * len(options))]

    def _choices(self, world: WorldState, exclude: int,
                 game: Game) -> tuple[bool, tuple[int, ...], tuple[int, ...]]:
        """(goes on with ``exclude``, the random move's options, the greedy move's ties) for
        the human at ``world.pos`` in ``game``'s world, cached by what the human knows."""
        pos = world.pos
        believed = game.human_believed(world)
        known = world.revealed & believed  # slippery cells the human knows for certain
        key = (believed, known, pos, exclude)
        found = self._choice_cache.get(key)
        if found is None:
            found = self._work_out_choices(pos, exclude, believed, known)
            if len(self._choice_cache) > 100_000:
                self._choice_cache.clear()
            self._choice_cache[key] = found
        return found

    def _work_out_choices(self, pos: int, exclude: int, believed: int,
                          known: int) -> tuple[bool, tuple[int, ...], tuple[int, ...]]:
        sim, row, holes = self.sim, self._table[pos], self._holes
        moves = self._moves[pos]
        allowed = tuple(d for d in moves if d != exclude) or moves
        if sim.random_walk:
            return False, allowed, allowed
        if not sim.safe_random_moves:  # the literal mover: any move, a hole-blind cut-off way
            blocked = holes | believed
            return False, allowed, self._ties(allowed, row, self._oracle.distances(blocked),
                                              self._oracle.distances(holes))
        blocked = holes | believed
        if exclude in moves and not blocked >> row[exclude] & 1 and all(
                blocked >> row[d] & 1 for d in moves if d != exclude):
            return True, (), ()  # told to do something else where all else is dangerous
        unholed = (tuple(d for d in allowed if not holes >> row[d] & 1)
                   or tuple(d for d in moves if not holes >> row[d] & 1) or allowed)
        wander = tuple(d for d in allowed if not blocked >> row[d] & 1) or unholed
        hard = holes | known
        cut_off = self._oracle.distances_crossing_fewest(hard, believed & ~known)
        return False, wander, self._ties(unholed, row, self._oracle.distances(blocked), cut_off)

    @staticmethod
    def _ties(options: tuple[int, ...], row: tuple[int, int, int, int], dist: tuple[int, ...],
              fallback: tuple[int, ...]) -> tuple[int, ...]:
        """The options closest to the goal on ``dist``, else on ``fallback``, else all."""
        for way in (dist, fallback):
            best = min(way[row[d]] for d in options)
            if best < UNREACHABLE:
                return tuple(d for d in options if way[row[d]] == best)
        return options
