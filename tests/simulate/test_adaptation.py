"""Issue 27, item 4: a user who answers interruptions and take-controls differently.

What holds: Bayes-POMCP's compliance belief learns each type apart (below). What does not yet
show at the studies' budget is a change in the mix of answers: the shipped steering prior
decides nearly every answer, and with a weaker prior the contrast between populations is
within noise (bench/adaptation.py; docs/simulation-results.md, "Issue 27")."""

from __future__ import annotations

import random

from backend.domain import RoundParams
from backend.domain.actions import RobotAction
from backend.episodes import play_round
from backend.humans import parse_human
from backend.map_library import load_maps
from backend.planning.pomcp import PlannerConfig
from backend.policies.planner import PlannerPolicy, bayes_pomcp


def test_the_belief_learns_each_intervention_type_apart() -> None:
    grid = load_maps()["MAP4"]
    factory = parse_human("typed:preset=follows_interrupts")  # 0.95 and 0.05
    actions = (int(RobotAction.NO_ASSIST), int(RobotAction.INTERRUPT),
               int(RobotAction.TAKE_CONTROL))
    learnt = []
    for seed in range(6):
        policy = PlannerPolicy(bayes_pomcp(PlannerConfig(n_sims=30), robot_actions=actions,
                                           preferred_visits=0))
        result = play_round(grid, factory(grid), policy, RoundParams(max_steps=200),
                            random.Random(seed))
        kinds = {r.outcome.effective_robot_action for r in result.steps}
        if {RobotAction.INTERRUPT, RobotAction.TAKE_CONTROL} <= kinds:
            belief = policy.belief
            learnt.append((belief.mean_compliance(int(RobotAction.INTERRUPT)),
                           belief.mean_compliance(int(RobotAction.TAKE_CONTROL))))
    assert len(learnt) >= 3
    # every round that tried both ends believing interruptions far likelier to be followed
    assert all(interrupt > take_control + 0.2 for interrupt, take_control in learnt)
    # explained types were never tried: their counts stay at the prior
    assert policy.belief.mean_compliance(int(RobotAction.INTERRUPT_EXPLAIN)) == 0.5
