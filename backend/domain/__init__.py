"""The mixed-initiative Frozen-Lake domain: maps, rules, knowledge, paths and explanations.

Pure Python: no web, database or file I/O. Randomness always comes in as an argument.
"""

from backend.domain.actions import (
    HumanAction,
    HumanResponse,
    InterventionKind,
    RobotAction,
    classify_response,
)
from backend.domain.errors import DomainError, IllegalActionError, MapError
from backend.domain.explanations import OwnMove, Reason, RobotMessage
from backend.domain.generator import generate_map, generate_map_set
from backend.domain.grid import Direction, GridMap, Layout, cells_of, mask_of
from backend.domain.mapfile import check_reachable, format_map_text, parse_map_text
from backend.domain.paths import UNREACHABLE, DistanceOracle
from backend.domain.rules import Game, RewardParts, RoundParams, WorldState
from backend.domain.turns import TurnOutcome, resolve_turn
from backend.domain.views import HumanView, RobotView, human_view, robot_view

__all__ = [
    "UNREACHABLE",
    "Direction",
    "DistanceOracle",
    "DomainError",
    "Game",
    "GridMap",
    "HumanAction",
    "HumanResponse",
    "HumanView",
    "IllegalActionError",
    "InterventionKind",
    "Layout",
    "MapError",
    "OwnMove",
    "Reason",
    "RewardParts",
    "RobotAction",
    "RobotMessage",
    "RobotView",
    "RoundParams",
    "TurnOutcome",
    "WorldState",
    "cells_of",
    "check_reachable",
    "classify_response",
    "format_map_text",
    "generate_map",
    "generate_map_set",
    "human_view",
    "mask_of",
    "parse_map_text",
    "resolve_turn",
    "robot_view",
]
