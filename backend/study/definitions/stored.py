"""Reading rules and study versions back from the database, including ones stored by older code.

A round stores its rules (``Round.rules``, ``asdict(RoundParams)``) and a study version stores
its whole config (``Study.config``) when they begin, and both are read back for every turn, a
replay, or a participant who entered an older version. Rules added later are missing from
what was stored earlier, and that data was played without them: so a missing rule reads as the
behaviour the older code had, never as today's default. Otherwise a replay of an old round would
disagree with its log, and a participant half-way through an old version would meet a robot
that follows other rules than in their earlier rounds.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from backend.domain.rules import RoundParams
from backend.study.definitions.study import StudyConfig

# The paper's intervention rules became round parameters (on by default) after rounds had been
# stored without them; those rounds let the robot intervene right after an interruption or a
# detection.
LEGACY_RULES: Mapping[str, Any] = {"cede_after_interruption": False,
                                   "cede_after_detection": False,
                                   # later still: the robot's way when it believes the goal
                                   # cut off ignored the cells it believed slippery
                                   "cut_off_crosses_fewest": False}


def round_params(rules: Mapping[str, Any]) -> RoundParams:
    """The parameters a stored round (or a decision request carrying its rules) was played
    with."""
    return RoundParams(**{**LEGACY_RULES, **rules})


def config_from_snapshot(snapshot: Mapping[str, Any]) -> StudyConfig:
    """A study version rebuilt from its stored config, with the rules it was run under."""
    rules = snapshot.get("rules")
    if not isinstance(rules, Mapping):  # not a stored snapshot: let validation say so
        return StudyConfig.model_validate(snapshot)
    return StudyConfig.model_validate({**snapshot, "rules": {**LEGACY_RULES, **rules}})
