"""Simulated humans for the mixed-initiative Frozen Lake (paper: "Simulated Human Experiments").

Pure Python: imports only the standard library and ``backend.domain``; every random draw comes
from the ``random.Random`` passed to ``act``.
"""

from backend.humans.base import HumanModel
from backend.humans.compliance import BetaSpec, Compliance
from backend.humans.dynamic import DynamicHuman, DynamicRules
from backend.humans.planner import KnowledgePlanner
from backend.humans.population import HumanFactory, parse_human, parse_population
from backend.humans.static import TYPED_PRESETS, StaticHuman

__all__ = [
    "TYPED_PRESETS",
    "BetaSpec",
    "Compliance",
    "DynamicHuman",
    "DynamicRules",
    "HumanFactory",
    "HumanModel",
    "KnowledgePlanner",
    "StaticHuman",
    "parse_human",
    "parse_population",
]
