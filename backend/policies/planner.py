"""Planning robots: Bayes-POMCP, its adversarial twin and the POMCP ablation.

All three are one ``PlannerPolicy`` with different switches (see the factories at the bottom):

* Bayes-POMCP: models the human's compliance with Beta counts, updates them after every real
  response, and searches with the team reward.
* Adv-Bayes-POMCP: the same, maximising the negated team reward.
* POMCP: no human model (simulated responses are a fair coin) and no belief update.

``robot_knowledge`` selects what the planner's simulator knows about the map: ``"robot"``
(honest: the robot's own, possibly wrong, knowledge; unseen cells count as safe) or
``"true_map"`` (the original implementation's shortcut, kept for comparison; needs the map).
"""

from __future__ import annotations

import random
from collections import Counter
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, replace
from typing import Any, Literal

from backend.domain.actions import HumanResponse, RobotAction
from backend.domain.grid import GridMap, Layout
from backend.domain.rules import Game, RoundParams
from backend.domain.views import RobotView
from backend.planning.compliance import ComplianceBelief
from backend.planning.pomcp import POMCP, PlannerConfig, SearchInfo
from backend.planning.team_model import (
    ALL_ROBOT_ACTIONS,
    ROLLOUTS,
    HumanSimConfig,
    TeamModel,
    TeamState,
)
from backend.policies.base import RobotDecision

Knowledge = Literal["robot", "true_map"]


@dataclass(frozen=True)
class PlannerPolicyConfig:
    name: str = "bayes_pomcp"
    search: PlannerConfig = field(default_factory=PlannerConfig)
    human: HumanSimConfig = field(default_factory=HumanSimConfig)
    n_particles: int = 1000
    sign: float = 1.0  # -1: adversarial
    update_belief: bool = True
    robot_knowledge: Knowledge = "robot"
    robot_actions: tuple[int, ...] = ALL_ROBOT_ACTIONS
    reuse_tree: bool = True
    # How new leaves are valued: "uniform" (the paper's rollouts with uniformly random robot
    # answers; the default), "no_assist" (rollouts without interventions) or "estimate" (a
    # closed form: about 5x faster; see docs/simulation-results.md for how it compares).
    rollout: str = "uniform"

    def __post_init__(self) -> None:
        if self.robot_knowledge not in ("robot", "true_map"):
            raise ValueError("robot_knowledge must be 'robot' or 'true_map'")
        if not self.robot_actions or any(a not in ALL_ROBOT_ACTIONS for a in self.robot_actions):
            raise ValueError("robot_actions must be a non-empty subset of the robot actions")
        if int(RobotAction.NO_ASSIST) not in self.robot_actions:
            raise ValueError("robot_actions must include no-assist")
        if self.rollout not in ROLLOUTS:
            raise ValueError(f"rollout must be one of {', '.join(ROLLOUTS)}")
        if self.n_particles < 1:
            raise ValueError("n_particles must be at least 1")


class PlannerPolicy:
    def __init__(self, config: PlannerPolicyConfig, *, true_map: GridMap | None = None) -> None:
        if config.robot_knowledge == "true_map" and true_map is None:
            raise ValueError("robot_knowledge='true_map' needs the true map")
        self.config = config
        self.name = config.name
        self._true_map = true_map
        self.reset()

    def reset(self) -> None:
        cfg = self.config
        self.belief = ComplianceBelief.uniform(cfg.n_particles, categories=cfg.human.categories)
        self._planner: POMCP[TeamState, int, int] | None = None
        self._last_action: int | None = None
        self._games: dict[tuple[int, RoundParams], Game] = {}

    def snapshot(self) -> dict[str, Any]:
        """The compliance belief as distinct particles with their multiplicities (a handful of
        numbers: with the paper's uniform prior every particle is the same). The search tree is
        not kept: a restored policy searches from a fresh tree."""
        counts = Counter(self.belief.particles)
        return {"categories": self.belief.categories,
                "particles": [[*p, n] for p, n in counts.items()]}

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

    def decide(self, view: RobotView, rng: random.Random) -> RobotDecision:
        cfg = self.config
        if cfg.update_belief and view.response is not HumanResponse.NO_INTERVENTION:
            self.belief = self.belief.update(view.state.prev_robot, view.response, rng)
        model = TeamModel(self._game_for(view), cfg.human, sign=cfg.sign,
                          robot_actions=cfg.robot_actions, rollout=cfg.rollout)
        human = int(view.human_action)
        # identical particles carry no more information than one of them
        counts = self.belief.distinct if len(self.belief.distinct) == 1 else self.belief.particles
        particles = [TeamState(view.state, human, c) for c in counts]
        planner = self._planner
        if planner is None or self._last_action is None or not cfg.reuse_tree:
            planner = POMCP(model, cfg.search, particles)
        else:
            child = planner.root.actions and planner.root.actions.get(self._last_action)
            node = child.children.get(human) if child else None
            consistent = bool(node and node.particles and node.particles[0].world == view.state)
            planner.set_model(model)
            planner.update(self._last_action, human, rng, particles=particles,
                           keep_subtree=consistent)
        self._planner = planner
        if view.human_action.is_detect:  # the rules allow no intervention on a detection
            action = int(RobotAction.NO_ASSIST)
            info: dict[str, Any] = {"searched": False}
        else:
            action, search = planner.plan(rng)
            info = self._info(search)
        self._last_action = action
        info["belief"] = self.belief.summary()
        info["robot_knowledge"] = cfg.robot_knowledge
        return RobotDecision(RobotAction(action), info)

    def _game_for(self, view: RobotView) -> Game:
        """The world the simulator uses: the true map, or a map of the robot's beliefs."""
        if self._true_map is not None and self.config.robot_knowledge == "true_map":
            key = (-1, view.params)
            grid = self._true_map
        else:
            key = (view.believed_slippery, view.params)
            grid = belief_map(view.layout, view.believed_slippery)
        game = self._games.get(key)
        if game is None:
            if len(self._games) > 64:
                self._games.clear()
            game = self._games[key] = Game(grid, view.params)
        return game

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
            "robot_knowledge": cfg.robot_knowledge,
            "robot_actions": [RobotAction(a).name.lower() for a in cfg.robot_actions],
        }


def belief_map(layout: Layout, believed_slippery: int) -> GridMap:
    """A map whose truth is what the robot believes: its slippery cells are exactly the cells
    it believes slippery and nobody perceives anything wrongly."""
    return GridMap(layout=layout, slippery=believed_slippery)


def bayes_pomcp(search: PlannerConfig | None = None, **overrides: Any) -> PlannerPolicyConfig:
    base = PlannerPolicyConfig(name="bayes_pomcp", search=search or PlannerConfig())
    return replace(base, **overrides)


def adversarial_bayes_pomcp(search: PlannerConfig | None = None,
                            **overrides: Any) -> PlannerPolicyConfig:
    base = PlannerPolicyConfig(name="adv_bayes_pomcp", search=search or PlannerConfig(),
                               sign=-1.0)
    return replace(base, **overrides)


def pomcp(search: PlannerConfig | None = None, *, random_walk_human: bool = False,
          **overrides: Any) -> PlannerPolicyConfig:
    """The ablation: no human model and no belief update. ``random_walk_human`` adds the
    original's second difference (a random walker in the rollouts) as a separate switch."""
    human = HumanSimConfig(learn_compliance=False, random_walk=random_walk_human)
    base = PlannerPolicyConfig(name="pomcp", search=search or PlannerConfig(), human=human,
                               update_belief=False)
    return replace(base, **overrides)
