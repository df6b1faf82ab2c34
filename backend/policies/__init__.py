"""Robot policies behind one interface (``RobotPolicy.decide(view, rng)``). Pure Python."""

from backend.policies.base import NoAssistPolicy, RobotDecision, RobotPolicy
from backend.policies.heuristic import HeuristicPolicy

__all__ = ["HeuristicPolicy", "NoAssistPolicy", "RobotDecision", "RobotPolicy"]
