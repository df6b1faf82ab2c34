"""Study definitions: what a study is, as its files say, before anyone takes part.

Owns the study configuration (``sections`` holds one model per block of the YAML file,
``study`` the whole ``StudyConfig`` with the rules that span blocks and a participant's map
order, ``loading`` reading files and folders, ``files`` the YAML and error-report helpers),
the questionnaires (``instruments``), the counterbalancing schemes (``counterbalance``), the
pages a participant goes through (``plan``) and rebuilding an older study version from its
stored snapshot (``stored``).

May import: ``backend.domain``, ``backend.map_library`` and ``backend.study.errors``; nothing
else of the application (no database, no web, no other part of ``backend.study``). The names
below are the package's public API: ``from backend.study.definitions import StudyConfig``.
"""

from backend.study.definitions.loading import (
    INSTRUMENTS_DIR,
    STUDY_CONFIG_DIR,
    default_map_names,
    load_studies,
    load_study,
    parse_study,
)
from backend.study.definitions.sections import (
    PLANNER_POLICIES,
    REDIRECT_PLACEHOLDERS,
    CapacityConfig,
    CompletionConfig,
    ConditionConfig,
    ConsentConfig,
    MapsConfig,
    PlannerSettings,
    PolicyName,
    QuestionnairesConfig,
    RecruitmentConfig,
    RulesConfig,
    StyleName,
    WarmupRound,
)
from backend.study.definitions.study import StudyConfig, map_order

__all__ = [
    "INSTRUMENTS_DIR", "PLANNER_POLICIES", "REDIRECT_PLACEHOLDERS", "STUDY_CONFIG_DIR",
    "CapacityConfig", "CompletionConfig", "ConditionConfig", "ConsentConfig", "MapsConfig",
    "PlannerSettings", "PolicyName", "QuestionnairesConfig", "RecruitmentConfig", "RulesConfig",
    "StudyConfig", "StyleName", "WarmupRound", "default_map_names", "load_studies",
    "load_study", "map_order", "parse_study",
]
