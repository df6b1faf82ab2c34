"""POMCP (Silver & Veness 2010): Monte-Carlo tree search over action-observation histories.

Each history node keeps an unweighted particle belief; each action node its visit count and
mean return. ``plan()`` runs simulations until ``n_sims`` or ``max_time_s`` (whichever comes
first) and returns ``(action, info)``; ``update(action, observation)`` moves the root to the
observed history and keeps that subtree (tree reuse), reinvigorating the belief when too few
particles reached it.

Domain knowledge enters as a prior the search can overrule (Silver & Veness' "preferred
actions"): a model may name ``preferred_actions(state)``; when a node is expanded each of them
starts with ``preferred_visits`` pretend visits at ``preferred_value`` (None: the new node's
own leaf estimate, i.e. the value of the default policy the preference stands for). The
pretend visits weigh less and less as real ones accumulate, so more search moves the answer
toward the search's own estimate. ``final="visits"`` answers with the most visited root
action (the robust choice when values rest on few samples), ``"value"`` with the best valued.

Opt-in against starving an action when returns spread far wider than one step's rewards
(Tiger): ``exploration_scale="range"`` scales UCB's constant by the spread of returns seen at
each node; ``backup="bellman"`` values an action by its mean reward plus its children's
discounted values, so unlucky early returns stop holding it down.

Errors: PlanningError
├── an invalid PlannerConfig
└── planning from an empty belief
"""

from __future__ import annotations

import gc
import math
import random
import time
from collections.abc import Hashable, Sequence
from dataclasses import dataclass, field
from typing import Any, Generic, TypeVar

from backend.planning.config import Backup, ExplorationScale, Final, PlannerConfig, PlanningError
from backend.planning.model import GenerativeModel, RolloutModel

__all__ = ["POMCP", "Backup", "ExplorationScale", "Final", "PlannerConfig", "PlanningError",
           "SearchInfo"]

S = TypeVar("S")
A = TypeVar("A", bound=Hashable)
Obs = TypeVar("Obs", bound=Hashable)


@dataclass
class SearchInfo:
    n_sims: int
    elapsed_s: float
    action_values: dict[Any, float]
    visit_counts: dict[Any, int]
    max_depth_reached: int
    root_particles: int
    extra: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return {"n_sims": self.n_sims, "elapsed_s": self.elapsed_s,
                "action_values": {str(k): v for k, v in self.action_values.items()},
                "visit_counts": {str(k): v for k, v in self.visit_counts.items()},
                "max_depth_reached": self.max_depth_reached,
                "root_particles": self.root_particles, **self.extra}


class ActionNode:
    __slots__ = ("children", "m2", "n", "value")

    def __init__(self) -> None:
        self.n = 0
        self.value = 0.0
        self.m2 = 0.0  # sum of squared deviations of the returns (Welford), for their spread
        self.children: dict[Any, HistoryNode] = {}


class HistoryNode:
    __slots__ = ("actions", "n", "particles")

    def __init__(self) -> None:
        self.n = 0
        self.particles: list[Any] = []
        self.actions: dict[Any, ActionNode] | None = None  # None until expanded


# Subclasses carry the opt-in settings' statistics, so the default search never pays for them.
class StatsActionNode(ActionNode):
    __slots__ = ("reward", "weighted")

    def __init__(self) -> None:
        super().__init__()
        self.reward = 0.0  # mean immediate reward
        self.weighted = 0.0  # sum over children of N(hao) * V(hao)


class StatsHistoryNode(HistoryNode):
    __slots__ = ("hi", "lo", "v")

    def __init__(self) -> None:
        super().__init__()
        self.lo, self.hi = math.inf, -math.inf  # the returns seen through this node
        self.v = 0.0  # the Bellman value: the best tried action's


class POMCP(Generic[S, A, Obs]):
    def __init__(
        self,
        model: GenerativeModel[S, A, Obs],
        config: PlannerConfig,
        initial_belief: Sequence[S],
    ) -> None:
        self.model = model
        self.config = config
        self._plain = config.exploration_scale == "fixed" and config.backup == "mean"
        self._scaled = config.exploration_scale == "range"
        self._bellman = config.backup == "bellman"
        self._node: type[HistoryNode] = HistoryNode if self._plain else StatsHistoryNode
        self.root = self._node()
        self.root.particles = list(initial_belief)
        self.last_update_deprived = False
        self._depth_limit = config.depth_limit
        self._c = config.exploration  # one attribute lookup less in _ucb
        self._rollout = model.rollout if isinstance(model, RolloutModel) else None
        self._preferred = self._preference(model)
        self._deepest = 0

    def set_model(self, model: GenerativeModel[S, A, Obs]) -> None:
        """Swap the model (e.g. the robot learnt something about the map); the tree stays."""
        self.model = model
        self._rollout = model.rollout if isinstance(model, RolloutModel) else None
        self._preferred = self._preference(model)

    def _preference(self, model: GenerativeModel[S, A, Obs]) -> Any:
        pick = getattr(model, "preferred_actions", None)
        return pick if callable(pick) and self.config.preferred_visits > 0 else None

    # --- search --------------------------------------------------------------------------
    def plan(self, rng: random.Random | None = None) -> tuple[A, SearchInfo]:
        cfg = self.config
        rng = rng if rng is not None else random.Random(cfg.seed)
        root = self.root
        if not root.particles:
            raise PlanningError("the root belief has no particles to plan from")
        started = time.perf_counter()
        deadline = started + cfg.max_time_s if cfg.max_time_s is not None else math.inf
        budget = cfg.n_sims if cfg.n_sims >= 1 else math.inf
        particles = root.particles
        self._deepest = 0
        sims = 0
        # The tree holds no reference cycles, so reference counting frees it; pausing the
        # cyclic collector keeps it from re-scanning thousands of new nodes mid-search.
        collecting = gc.isenabled()
        simulate = self._simulate if self._plain else self._simulate_stats
        gc.disable()
        try:
            while sims < budget:
                state = particles[int(rng.random() * len(particles))]
                simulate(state, root, 0, rng)  # type: ignore[arg-type]
                sims += 1
                if time.perf_counter() >= deadline:
                    break
        finally:
            if collecting:
                gc.enable()
        elapsed = time.perf_counter() - started
        assert root.actions is not None
        action = self._answer(root)
        info = SearchInfo(
            n_sims=sims,
            elapsed_s=elapsed,
            action_values={a: node.value for a, node in root.actions.items() if node.n},
            visit_counts={a: node.n for a, node in root.actions.items()},
            max_depth_reached=self._deepest,
            root_particles=len(particles),
        )
        if self._scaled and isinstance(root, StatsHistoryNode):
            info.extra["root_exploration"] = cfg.exploration * (root.hi - root.lo)
        return action, info

    def _simulate(self, state: S, node: HistoryNode, depth: int, rng: random.Random) -> float:
        if depth > self._depth_limit:
            return 0.0
        if depth > self._deepest:
            self._deepest = depth
        model = self.model
        if node.actions is None:  # a new leaf: expand it, estimate its value by a rollout
            node.actions = {a: ActionNode() for a in model.actions(state)}
            node.n += 1
            value = self._estimate(state, depth, rng)
            if self._preferred is not None:
                self._seed_preferred(node, state, value)
            return value
        action, anode = self._ucb(node, rng, depth == 0)
        nxt, obs, reward, terminal = model.step(state, action, rng)
        if terminal:
            ret = reward
        else:
            child = anode.children.get(obs)
            if child is None:
                child = anode.children[obs] = HistoryNode()
            if len(child.particles) < self.config.max_node_particles:
                child.particles.append(nxt)
            ret = reward + self.config.gamma * self._simulate(nxt, child, depth + 1, rng)
        node.n += 1
        anode.n += 1
        delta = ret - anode.value
        anode.value += delta / anode.n
        anode.m2 += delta * (ret - anode.value)
        return ret

    def _simulate_stats(self, state: S, node: StatsHistoryNode, depth: int,
                        rng: random.Random) -> float:
        """``_simulate`` for the opt-in settings: also records each node's spread of returns
        and, with backup="bellman", backs up values instead of returns. Returns the sampled
        return, as ``_simulate`` does."""
        if depth > self._depth_limit:
            return 0.0
        if depth > self._deepest:
            self._deepest = depth
        model = self.model
        if node.actions is None:
            node.actions = {a: StatsActionNode() for a in model.actions(state)}
            node.n += 1
            node.lo = node.hi = node.v = self._estimate(state, depth, rng)
            if self._preferred is not None:
                self._seed_preferred(node, state, node.v)
            return node.v
        scale = node.hi - node.lo if self._scaled else 1.0
        action, anode = self._ucb(node, rng, depth == 0, scale)
        nxt, obs, reward, terminal = model.step(state, action, rng)
        gamma = self.config.gamma
        stats: StatsActionNode = anode  # type: ignore[assignment]
        if terminal:
            ret = reward
        else:
            child: StatsHistoryNode | None = anode.children.get(obs)  # type: ignore[assignment]
            if child is None:
                child = StatsHistoryNode()
                anode.children[obs] = child
            if len(child.particles) < self.config.max_node_particles:
                child.particles.append(nxt)
            before = child.n * child.v
            ret = reward + gamma * self._simulate_stats(nxt, child, depth + 1, rng)
            stats.weighted += child.n * child.v - before  # a cut-off child adds nothing
        node.n += 1
        anode.n += 1
        if self._bellman:  # terminal and cut-off steps count in N(ha) with value 0 after
            stats.reward += (reward - stats.reward) / anode.n
            anode.value = stats.reward + gamma * stats.weighted / anode.n
            node.v = max(other.value for other in node.actions.values() if other.n)
        else:
            delta = ret - anode.value
            anode.value += delta / anode.n
            anode.m2 += delta * (ret - anode.value)
        if ret < node.lo:
            node.lo = ret
        if ret > node.hi:
            node.hi = ret
        return ret

    def _ucb(self, node: HistoryNode, rng: random.Random, at_root: bool = False,
             scale: float = 1.0) -> tuple[A, ActionNode]:
        assert node.actions is not None
        floor = max(1, self.config.root_min_visits) if at_root else 1
        untried = [a for a, child in node.actions.items() if child.n < floor]
        if untried:
            action = untried[int(rng.random() * len(untried))] if len(untried) > 1 else untried[0]
            return action, node.actions[action]
        log_n = math.log(node.n)
        c = self._c * scale
        best_score = -math.inf
        best: tuple[A, ActionNode] | None = None
        for action, child in node.actions.items():
            score = child.value + c * math.sqrt(log_n / child.n)
            if score > best_score:
                best_score, best = score, (action, child)
        assert best is not None
        return best

    def _estimate(self, state: S, depth: int, rng: random.Random) -> float:
        if self._rollout is not None:
            return self._rollout(state, rng, depth, self._depth_limit, self.config.gamma)
        model, gamma = self.model, self.config.gamma
        total, discount = 0.0, 1.0
        while depth <= self._depth_limit:
            options = model.actions(state)
            action = options[int(rng.random() * len(options))]
            state, _, reward, terminal = model.step(state, action, rng)
            total += discount * reward
            if terminal:
                break
            discount *= gamma
            depth += 1
        return total

    def _seed_preferred(self, node: HistoryNode, state: S, estimate: float) -> None:
        """Start the model's preferred actions with pretend visits (a prior that fades)."""
        assert node.actions is not None
        visits = self.config.preferred_visits
        value = self.config.preferred_value
        value = estimate if value is None else value
        for action in self._preferred(state):
            anode = node.actions.get(action)
            if anode is None or anode.n:
                continue
            anode.n = visits
            anode.value = value
            if isinstance(anode, StatsActionNode):
                anode.reward = value  # its Bellman value starts at the prior too
            node.n += visits

    def _answer(self, node: HistoryNode) -> A:
        """The root's answer: the best valued tried action (ties: the more visited), or with
        ``final="visits"`` the most visited (ties: the better valued)."""
        assert node.actions is not None
        tried = [(child.value, child.n, a) for a, child in node.actions.items() if child.n]
        if not tried:
            return next(iter(node.actions))  # type: ignore[no-any-return]
        if self.config.final == "visits":
            return max(tried, key=lambda t: (t[1], t[0]))[2]  # type: ignore[no-any-return]
        return max(tried, key=lambda t: (t[0], t[1]))[2]  # type: ignore[no-any-return]

    # --- tree reuse ----------------------------------------------------------------------
    def update(self, action: A, observation: Obs, rng: random.Random, *,
               particles: Sequence[S] | None = None, keep_subtree: bool = True) -> None:
        """Make the history (root, action, observation) the new root.

        ``particles`` replaces the new root's belief with the caller's exact posterior (as
        Bayes-POMCP does); otherwise the particles that simulations left there are used and,
        if fewer than ``min_particles``, topped up by rejection sampling from the old root
        (reinvigoration). Never raises for an unexpected observation.
        """
        old = self.root
        anode = old.actions.get(action) if old.actions else None
        child = anode.children.get(observation) if anode and keep_subtree else None
        new = child if child is not None else self._node()
        self.last_update_deprived = False
        if particles is not None:
            new.particles = list(particles)
        elif len(new.particles) < self.config.min_particles:
            self._reinvigorate(old, new, action, observation, rng)
        self.root = new

    def _reinvigorate(self, old: HistoryNode, new: HistoryNode, action: A, observation: Obs,
                      rng: random.Random) -> None:
        source = old.particles
        want = self.config.min_particles
        tries = 0
        while source and len(new.particles) < want and tries < self.config.reinvigoration_tries:
            tries += 1
            state = source[rng.randrange(len(source))]
            nxt, obs, _, _ = self.model.step(state, action, rng)
            if obs == observation:
                new.particles.append(nxt)
        if not new.particles:
            # nothing consistent with the observation: keep planning from the prior belief
            # moved one step, rather than failing the real interaction
            self.last_update_deprived = True
            for state in source[:want]:
                new.particles.append(self.model.step(state, action, rng)[0])
