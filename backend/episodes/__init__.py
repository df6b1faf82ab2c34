"""Playing whole rounds: the one loop the server, the simulations and the bots share."""

from backend.episodes.runner import RoundResult, StepRecord, play_round

__all__ = ["RoundResult", "StepRecord", "play_round"]
