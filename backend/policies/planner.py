"""Planning robots: Bayes-POMCP, its adversarial twin and the POMCP ablation.

All three are one ``PlannerPolicy`` with different switches (see the factories at the bottom):

* Bayes-POMCP: models the human's compliance with Beta counts, updates them after every real
  response, and searches with the team reward.
* Adv-Bayes-POMCP: the same, maximising the negated team reward.
* POMCP: no human model (simulated responses are a fair coin) and no belief update.

``world_model`` selects the worlds the planner's simulator plays in:

* ``"belief"`` (the default): complete worlds sampled from the robot's belief about the map
  (its readings, what has been revealed and a perception model, ``MapPrior``); root particles
  pair them with the compliance counts, so the search weighs the chance that a cell the robot
  reads as slippery is safe, and the reverse;
* ``"robot_map"``: one world in which the robot's beliefs are the truth (cells it reads as
  slippery are certain falls, unseen cells safe), the earlier default, kept for comparison;
* ``"true_map"``: the true map (the original implementation's shortcut; needs the map). With
  the user's compliance as ``compliance_prior`` this is the oracle used as an upper bound.

Every decision records the setting.
"""

from __future__ import annotations

import random
import time
from collections import Counter
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, replace
from typing import Any, Literal

from backend.domain.actions import HumanResponse, RobotAction
from backend.domain.errors import MapError
from backend.domain.grid import GridMap, Layout
from backend.domain.paths import DistanceOracle
from backend.domain.rules import Game, RoundParams, WorldState
from backend.domain.views import RobotView
from backend.planning.compliance import ComplianceBelief
from backend.planning.map_tilt import PAPER_TILT, MapTilt, TiltedSampler
from backend.planning.pomcp import POMCP, PlannerConfig, SearchInfo
from backend.planning.team_model import (
    ALL_ROBOT_ACTIONS,
    ROLLOUTS,
    HumanSimConfig,
    TeamModel,
    TeamState,
    pack_observation,
)
from backend.planning.worlds import MapPrior, RobotKnowledge, WorldSampler
from backend.policies.base import RobotDecision

MIN_WORLDS = 4  # worlds drawn however short the time bound
WORLD_DRAW_S = 0.01  # what drawing one tilted world costs (about 8 ms on the 2-core machine)
MIN_SEARCH_S = 0.01  # the search's least time when drawing worlds used the bound

WorldModel = Literal["belief", "robot_map", "true_map"]
WORLD_MODELS = ("belief", "robot_map", "true_map")


@dataclass(frozen=True)
class PlannerPolicyConfig:
    name: str = "bayes_pomcp"
    search: PlannerConfig = field(default_factory=PlannerConfig)
    human: HumanSimConfig = field(default_factory=HumanSimConfig)
    n_particles: int = 1000
    sign: float = 1.0  # -1: adversarial
    update_belief: bool = True
    world_model: WorldModel = "belief"
    n_worlds: int = 32  # complete worlds sampled per decision ("belief")
    map_prior: MapPrior = field(default_factory=MapPrior)
    # the maps' structure on top of the prior's rates (``backend.planning.map_tilt``: walls
    # across the short ways, views that show no way), fitted to the paper's study maps; the
    # study server plans generated maps with the generator's (STUDY_PRIOR, STUDY_TILT).
    # None: independent cells
    map_tilt: MapTilt | None = PAPER_TILT
    # the compliance counts every particle starts from (default Beta(1,1) per type)
    compliance_prior: tuple[int, ...] | None = None
    robot_actions: tuple[int, ...] = ALL_ROBOT_ACTIONS
    # the search's prior: every new node starts the model's default answer (the steering
    # robot's: take control when the move leaves the robot's path; the adversary's: let it
    # through) with this many pretend visits at the node's leaf value, as Silver & Veness'
    # preferred actions; real simulations overrule it (0: no prior)
    preferred_visits: int = 50
    # the answer is the most visited root action (values resting on a few simulations are
    # noise), or with "value" the best valued
    final: str = "visits"
    # the sampled worlds are weighed by how likely the human's latest proposals are in each
    # (0: not at all; more than the current one overweighs the imagined human's model)
    proposals_read: int = 1
    # each proposal's likelihood gets this floor (real people are not exactly the imagined
    # human): the higher, the less one proposal moves the weights
    proposal_floor: float = 0.05
    reuse_tree: bool = True
    # How new leaves are valued: "estimate" (the default: the pending move answered by a
    # steering robot, then its walk to the goal, valued to the end of the round), "uniform" (the
    # paper's rollouts with uniformly random robot answers) or "no_assist" (rollouts without
    # interventions); see docs/simulation-results.md for how they compare.
    rollout: str = "estimate"
    # how the leaf walk is valued in "belief" worlds: "pooled" (the default) averages the
    # steering robot's exact walk over ``leaf_worlds`` of the root's sampled worlds (the
    # posterior mean of the walk: it sees the walls the tilted worlds carry, and root values
    # come out calibrated); "sampled" walks each simulation's own world (unbiased, noisier);
    # "expected" charges every cell its marginal chance of a fall (cheap, but blind to walls:
    # about 20 points optimistic, and more search exploits it; docs/simulation-results.md)
    leaf_walk: str = "pooled"
    leaf_worlds: int = 8  # "pooled": the walk's mean over this many of the root's worlds

    def __post_init__(self) -> None:
        if self.world_model not in WORLD_MODELS:
            raise ValueError(f"world_model must be one of {', '.join(WORLD_MODELS)}")
        if self.preferred_visits < 0:
            raise ValueError("preferred_visits must not be negative")
        if self.final not in ("value", "visits"):
            raise ValueError("final must be 'value' or 'visits'")
        if self.proposals_read < 0:
            raise ValueError("proposals_read must not be negative")
        if not 0 < self.proposal_floor <= 1:
            raise ValueError("proposal_floor must lie in (0, 1]")
        if self.n_worlds < 1:
            raise ValueError("n_worlds must be at least 1")
        if not self.robot_actions or any(a not in ALL_ROBOT_ACTIONS for a in self.robot_actions):
            raise ValueError("robot_actions must be a non-empty subset of the robot actions")
        if int(RobotAction.NO_ASSIST) not in self.robot_actions:
            raise ValueError("robot_actions must include no-assist")
        if self.rollout not in ROLLOUTS:
            raise ValueError(f"rollout must be one of {', '.join(ROLLOUTS)}")
        if self.leaf_walk not in ("sampled", "expected", "pooled"):
            raise ValueError("leaf_walk must be 'sampled', 'expected' or 'pooled'")
        if self.leaf_worlds < 1:
            raise ValueError("leaf_worlds must be at least 1")
        if self.n_particles < 1:
            raise ValueError("n_particles must be at least 1")


class PlannerPolicy:
    def __init__(self, config: PlannerPolicyConfig, *, true_map: GridMap | None = None) -> None:
        if config.world_model == "true_map" and true_map is None:
            raise ValueError("world_model='true_map' needs the true map")
        self.config = config
        self.name = config.name
        self._true_map = true_map
        self.reset()

    def reset(self) -> None:
        cfg = self.config
        self.belief = ComplianceBelief.uniform(cfg.n_particles, categories=cfg.human.categories,
                                               prior=cfg.compliance_prior)
        self._planner: POMCP[TeamState, int, int] | None = None
        self._last_action: int | None = None
        self._games: dict[tuple[int, RoundParams], Game] = {}
        self._pool: list[Game] = []  # sampled worlds still consistent with what the robot knows
        self._oracle: DistanceOracle | None = None
        self._sampler: WorldSampler | None = None
        # the human's latest proposals with the states they were made in: what the worlds
        # are weighed by (kept in the snapshot, so a restored policy weighs the same)
        self._proposals: list[tuple[WorldState, int]] = []
        # sampled worlds (slippery, human errors, robot errors) carried over from a snapshot:
        # drawing them costs more than a search, and a restored policy must plan the same
        self._restored: list[tuple[int, int, int]] = []

    def snapshot(self) -> dict[str, Any]:
        """The compliance belief as distinct particles with their multiplicities (a handful of
        numbers: with the paper's uniform prior every particle is the same). The search tree is
        not kept: a restored policy searches from a fresh tree."""
        counts = Counter(self.belief.particles)
        worlds = [[g.grid.slippery, g.grid.human_errors, g.grid.robot_errors]
                  for g in self._pool] if self._pool else [list(w) for w in self._restored]
        return {"categories": self.belief.categories,
                "particles": [[*p, n] for p, n in counts.items()],
                "proposals": [[*world, human] for world, human in self._proposals],
                "worlds": worlds}

    def restore(self, state: Mapping[str, Any]) -> None:
        self.reset()
        if not state:
            return
        k = self.config.human.categories
        rows = state.get("particles")
        if state.get("categories") != k or not isinstance(rows, list) or not rows:
            raise ValueError(f"a planner snapshot needs categories={k} and a list of particles")
        particles: list[tuple[int, ...]] = []
        width = 4 * k + 1
        for row in rows:
            if (not isinstance(row, list) or len(row) != width
                    or not all(isinstance(v, int) and v >= 1 for v in row)):
                raise ValueError(f"each particle is {width} positive integers (counts, copies)")
            particles += [tuple(row[:-1])] * row[-1]
        self.belief = ComplianceBelief.from_particles(particles, categories=k)
        self._proposals = [_proposal_of(row) for row in state.get("proposals", [])]
        worlds = state.get("worlds", [])
        if not isinstance(worlds, list) or not all(
                isinstance(w, list) and len(w) == 3
                and all(isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in w)
                for w in worlds):
            raise ValueError("worlds are lists of three bitmasks (slippery, human errors, "
                             "robot errors)")
        self._restored = [(w[0], w[1], w[2]) for w in worlds]

    def decide(self, view: RobotView, rng: random.Random) -> RobotDecision:
        """One answer. ``search.max_time_s`` bounds the whole decision: drawing worlds gets a
        budget of half of it, counted in worlds at ``WORLD_DRAW_S`` each (a count, not a
        clock, so a replay draws the same worlds on any machine; at least ``MIN_WORLDS``),
        and the search gets what is left."""
        cfg = self.config
        started = time.perf_counter()
        bound = cfg.search.max_time_s
        if cfg.update_belief and view.response is not HumanResponse.NO_INTERVENTION:
            self.belief = self.belief.update(view.state.prev_robot, view.response, rng)
        limit = cfg.n_worlds
        if bound is not None and cfg.map_tilt is not None:
            limit = max(MIN_WORLDS, min(limit, int(bound / 2 / WORLD_DRAW_S)))
        worlds = self._worlds(view, rng, limit)
        belief = cfg.world_model == "belief"
        pooled = tuple(worlds[:cfg.leaf_worlds]) if belief and cfg.leaf_walk == "pooled" else ()
        model = TeamModel(worlds[0], cfg.human, sign=cfg.sign,
                          robot_actions=cfg.robot_actions, rollout=cfg.rollout,
                          map_prior=cfg.map_prior if (belief and cfg.leaf_walk == "expected")
                          else None, leaf_worlds=pooled)
        human = int(view.human_action)
        # identical particles carry no more information than one of them
        counts = self.belief.distinct if len(self.belief.distinct) == 1 else self.belief.particles
        keep = cfg.proposals_read
        self._proposals = [*self._proposals, (view.state, human)][-keep:] if keep else []
        if len(worlds) > 1 and cfg.proposals_read:
            worlds = self._weigh_by_proposals(model, worlds, rng)
        n = max(len(counts), len(worlds))
        particles = [TeamState(view.state, human, counts[i % len(counts)],
                               worlds[i % len(worlds)]) for i in range(n)]
        planner = self._planner
        if planner is None or self._last_action is None or not cfg.reuse_tree:
            settings = replace(cfg.search, preferred_visits=cfg.preferred_visits,
                               final=cfg.final)  # type: ignore[arg-type]
            planner = POMCP(model, settings, particles)
        else:
            readings = view.believed_slippery & view.layout.around[view.pos]
            obs = pack_observation(readings, view.state.prev_fell, human)
            child = planner.root.actions and planner.root.actions.get(self._last_action)
            node = child.children.get(obs) if child else None
            consistent = bool(node and node.particles and node.particles[0].world == view.state)
            planner.set_model(model)
            planner.update(self._last_action, obs, rng, particles=particles,
                           keep_subtree=consistent)
        self._planner = planner
        if not view.can_intervene:  # the rules carry out any answer as no-assist: no search
            action = int(RobotAction.NO_ASSIST)
            info: dict[str, Any] = {"searched": False}
        else:
            if bound is not None:  # the search gets what drawing the worlds left
                left = max(MIN_SEARCH_S, bound - (time.perf_counter() - started))
                planner.config = replace(planner.config, max_time_s=left)
            action, search = planner.plan(rng)
            info = self._info(search)
        self._last_action = action
        info["belief"] = self.belief.summary()
        info["world_model"] = cfg.world_model
        info["worlds"] = len(worlds)
        return RobotDecision(RobotAction(action), info)

    def _weigh_by_proposals(self, model: TeamModel, worlds: list[Game],
                            rng: random.Random) -> list[Game]:
        """Root worlds drawn in proportion to how likely the human's latest proposals are in
        each (a human who steers around a cell may see it as slippery). A floor on each
        factor keeps every world possible: real people are not exactly the imagined human."""
        weights = []
        floor = self.config.proposal_floor
        for game in worlds:
            weight = 1.0
            for state, human in self._proposals:
                weight *= floor + model.proposal_likelihood(state, human, game)
            weights.append(weight)
        if max(weights) - min(weights) <= 1e-12 * max(weights):
            return worlds
        return rng.choices(worlds, weights=weights, k=len(worlds))

    def _worlds(self, view: RobotView, rng: random.Random, limit: int) -> list[Game]:
        """The worlds the simulator plays in (see the module docstring)."""
        cfg = self.config
        if cfg.world_model != "belief":
            if cfg.world_model == "true_map":
                assert self._true_map is not None
                key, grid = -1, self._true_map
            else:
                key = view.believed_slippery
                grid = belief_map(view.layout, view.believed_slippery)
            game = self._games.get((key, view.params))
            if game is None:
                if len(self._games) > 64:
                    self._games.clear()
                game = self._games[(key, view.params)] = Game(grid, view.params)
            return [game]
        if self._sampler is None or self._sampler.layout != view.layout:
            restored = self._restored_worlds(view)
            self._oracle = DistanceOracle(view.layout)
            self._sampler = (WorldSampler(view.layout, cfg.map_prior, self._oracle)
                             if cfg.map_tilt is None else
                             TiltedSampler(view.layout, cfg.map_prior, self._oracle,
                                           cfg.map_tilt))
            self._pool = [Game(grid, view.params, oracle=self._oracle) for grid in restored]
        sampler, oracle = self._sampler, self._oracle
        known = RobotKnowledge(seen=view.state.robot_seen, revealed=view.state.revealed,
                               believed_slippery=view.believed_slippery)
        # earlier draws that still agree with what the robot knows remain posterior draws
        pool = [g for g in self._pool
                if g.params == view.params and sampler.consistent(g.grid, known)]
        while len(pool) < limit:
            pool.append(Game(sampler.sample(known, rng), view.params, oracle=oracle))
        self._pool = pool
        return pool

    def _restored_worlds(self, view: RobotView) -> list[GridMap]:
        """The snapshot's worlds on this layout (a stored mask that does not fit it is
        refused: the snapshot belongs to another map)."""
        out = []
        for slippery, human, robot in self._restored:
            try:
                out.append(GridMap(layout=view.layout, slippery=slippery, human_errors=human,
                                   robot_errors=robot))
            except MapError as error:
                raise ValueError(f"a stored world does not fit this map: {error}") from None
        self._restored = []
        return out

    @staticmethod
    def _info(search: SearchInfo) -> dict[str, Any]:
        info = search.as_dict()
        info["action_values"] = {RobotAction(int(a)).name.lower(): round(v, 3)
                                 for a, v in search.action_values.items()}
        info["visit_counts"] = {RobotAction(int(a)).name.lower(): v
                                for a, v in search.visit_counts.items()}
        info["searched"] = True
        return info

    def describe(self) -> dict[str, Any]:
        cfg = self.config
        return {
            "policy": cfg.name,
            "search": asdict(cfg.search),
            "human_model": asdict(cfg.human),
            "n_particles": cfg.n_particles,
            "sign": cfg.sign,
            "update_belief": cfg.update_belief,
            "world_model": cfg.world_model,
            "n_worlds": cfg.n_worlds,
            "map_prior": asdict(cfg.map_prior),
            "map_tilt": asdict(cfg.map_tilt) if cfg.map_tilt is not None else None,
            "compliance_prior": list(cfg.compliance_prior) if cfg.compliance_prior else None,
            "rollout": cfg.rollout,
            "leaf_walk": cfg.leaf_walk,
            "preferred_visits": cfg.preferred_visits,
            "final": cfg.final,
            "robot_actions": [RobotAction(a).name.lower() for a in cfg.robot_actions],
        }


def _proposal_of(row: Any) -> tuple[WorldState, int]:
    if not isinstance(row, list) or len(row) != len(WorldState._fields) + 1:
        raise ValueError("each proposal is a world state's fields and the human action")
    *fields, human = row
    if not all(isinstance(v, int) for v in row):
        raise ValueError("a proposal's fields are integers and booleans")
    return WorldState(*fields), int(human)


def belief_map(layout: Layout, believed_slippery: int) -> GridMap:
    """A map whose truth is what the robot believes: its slippery cells are exactly the cells
    it believes slippery and nobody perceives anything wrongly."""
    return GridMap(layout=layout, slippery=believed_slippery)


def bayes_pomcp(search: PlannerConfig | None = None, **overrides: Any) -> PlannerPolicyConfig:
    base = PlannerPolicyConfig(name="bayes_pomcp", search=search or PlannerConfig())
    return replace(base, **overrides)


def adversarial_bayes_pomcp(search: PlannerConfig | None = None,
                            **overrides: Any) -> PlannerPolicyConfig:
    """Bayes-POMCP on the negated team reward. Its leaves are valued by rollouts in which the
    robot lets every move through (the human walking alone), not by the helpful steering
    robot's walk: an adversary that will not help later must not value a leaf as if it
    would. It then lowers team reward mostly by letting the human walk into what the human
    misjudges, stepping in on about one turn in eight (docs/simulation-results.md)."""
    base = PlannerPolicyConfig(name="adv_bayes_pomcp", search=search or PlannerConfig(),
                               sign=-1.0, rollout="no_assist")
    return replace(base, **overrides)


def oracle(true_map: GridMap, compliance: tuple[int, ...],
           search: PlannerConfig | None = None,
           **overrides: Any) -> PlannerPolicy:
    """The upper bound: Bayes-POMCP that plans on the true map and starts from the user's
    true compliance as counts (e.g. (75, 25) for a Beta(75, 25) user) for every type."""
    base = PlannerPolicyConfig(name="oracle", search=search or PlannerConfig(),
                               world_model="true_map", compliance_prior=compliance)
    return PlannerPolicy(replace(base, **overrides), true_map=true_map)


def pomcp(search: PlannerConfig | None = None, *, random_walk_human: bool = False,
          **overrides: Any) -> PlannerPolicyConfig:
    """The ablation: no human model and no belief update. ``random_walk_human`` adds the
    original's second difference (a random walker in the rollouts) as a separate switch."""
    human = HumanSimConfig(learn_compliance=False, random_walk=random_walk_human)
    base = PlannerPolicyConfig(name="pomcp", search=search or PlannerConfig(), human=human,
                               update_belief=False)
    return replace(base, **overrides)
