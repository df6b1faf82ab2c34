"""Piloting bots: simulated participants that play a study through the real HTTP API.

``python -m backend.bots --help`` runs them; ``run_bots`` is the same from Python. A bot's
moves come from the project's simulated human models (``backend.humans``), fed only with what
the participant's board shows.
"""

from backend.bots.client import BotParticipant, BotResult, Failure
from backend.bots.records import RoundRecord, TurnRecord
from backend.bots.runner import RunSettings, run_bots
from backend.bots.summary import render, summarise

__all__ = [
    "BotParticipant",
    "BotResult",
    "Failure",
    "RoundRecord",
    "RunSettings",
    "TurnRecord",
    "render",
    "run_bots",
    "summarise",
]
