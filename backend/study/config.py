"""One study's configuration (``study_config/<slug>.yaml``): Pydantic models and loaders.

``parse_study``/``load_study`` check structure (types, unknown fields, ranges) and then the
rules that span fields: unique condition ids and labels, maps that exist and suffice for the
main rounds, instruments that exist, demo/practice conditions that are declared or inline,
redirect placeholders, and which policies take a style or a planner block. Every problem is
reported at once as ``<file>: <field.path>: <problem> (line N). Fix: <what to do>``.

Checks that need the map library and the instruments run when those are given in the
validation context; the loaders always give them. ``content_hash`` identifies the validated
content (not the file's formatting or comments), so a data export can say exactly which
configuration produced it.
"""

from __future__ import annotations

import hashlib
import json
import string
from collections.abc import Collection
from pathlib import Path
from typing import Annotated, Any, Literal, Self
from urllib.parse import quote

from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from backend.domain.actions import RobotAction
from backend.domain.errors import MapError
from backend.domain.rules import RoundParams
from backend.map_library import load_maps
from backend.study.config_files import (
    PathArg,
    Problem,
    parse_yaml,
    raise_problems,
    read_text,
    repeats,
    rules_error,
    validation_problems,
)
from backend.study.config_rules import (
    PLANNER_POLICIES,
    policy_problems,
    study_problems,
)
from backend.study.counterbalance import CounterbalanceScheme
from backend.study.errors import ConfigError, NotFound
from backend.study.instruments import load_instruments

STUDY_CONFIG_DIR = Path(__file__).resolve().parents[2] / "study_config"
INSTRUMENTS_DIR = STUDY_CONFIG_DIR / "instruments"

PolicyName = Literal["no_assist", "heuristic", "bayes_pomcp", "adv_bayes_pomcp", "pomcp"]
StyleName = Literal["no_assist", "interrupt", "take_control", "interrupt_explain",
                    "take_control_explain"]
REDIRECT_PLACEHOLDERS = frozenset({"completion_code", "participant_code"})

Slug = Annotated[str, Field(pattern=r"^[a-z0-9_-]+$", max_length=64,
                            description="lower-case letters, digits, '-' and '_'")]
ConditionId = Annotated[str, Field(pattern=r"^[a-z0-9_]+$", max_length=64,
                                   description="lower-case letters, digits and '_'")]
Name = Annotated[str, Field(min_length=1, max_length=200)]
Seconds = Annotated[float, Field(gt=0, le=30, allow_inf_nan=False,
                                 description="seconds, more than 0 and at most 30")]


class _Frozen(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class RecruitmentConfig(_Frozen):
    params: tuple[Annotated[str, Field(pattern=r"^[A-Za-z0-9_.-]+$",
                                       description="a query parameter name")], ...] = ()
    participant_id_param: str | None = None  # identifies a person across visits

    @model_validator(mode="after")
    def _id_param_is_captured(self) -> Self:
        problems = [Problem(("params", i), f"{p!r} is already listed at params.{j}",
                            "list each parameter once") for i, p, j in repeats(self.params)]
        if self.participant_id_param is not None and self.participant_id_param not in self.params:
            problems.append(Problem(("participant_id_param",),
                                    f"{self.participant_id_param!r} is not in recruitment.params",
                                    "add it to recruitment.params or set it to null"))
        if problems:
            raise rules_error(problems)
        return self


class CompletionConfig(_Frozen):
    code: Annotated[str, Field(pattern=r"^[A-Za-z0-9_-]+$", max_length=64,
                               description="letters, digits, '-' and '_'")]
    redirect_url: str | None = None

    @model_validator(mode="after")
    def _redirect_placeholders(self) -> Self:
        if self.redirect_url is not None and (problems := _redirect_problems(self.redirect_url)):
            raise rules_error(problems)
        return self

    def redirect_for(self, participant_code: str) -> str | None:
        """The finished participant's redirect address, placeholders filled and URL-quoted."""
        if self.redirect_url is None:
            return None
        return self.redirect_url.format(completion_code=quote(self.code, safe=""),
                                        participant_code=quote(participant_code, safe=""))


def _redirect_problems(url: str) -> list[Problem]:
    where = ("redirect_url",)
    problems = []
    if not url.startswith(("https://", "http://")):
        problems.append(Problem(where, "is not a web address", "start it with https://"))
    try:
        fields = [(name, spec, conv) for _, name, spec, conv in string.Formatter().parse(url)
                  if name is not None]
    except ValueError as exc:
        return [*problems, Problem(where, f"has unbalanced braces ({exc})",
                                   "write placeholders as {completion_code} or "
                                   "{participant_code}; double a literal brace: {{ }}")]
    for name, spec, conv in fields:
        if name not in REDIRECT_PLACEHOLDERS or spec or conv:
            problems.append(Problem(where, f"placeholder {{{name}}} is not supported",
                                    "use only {completion_code} and {participant_code}"))
    return problems


class ConsentConfig(_Frozen):
    text: Annotated[str, Field(min_length=1)]


_CEDE = "true = the paper's rule: the robot cannot step in on the move right after {}"


class RulesConfig(_Frozen):
    """The round parameters (``backend.domain.rules.RoundParams``); defaults are the paper's."""

    max_steps: int = Field(default=80, ge=1)
    alpha: float = Field(default=10.0, ge=0, allow_inf_nan=False)
    rho: float = Field(default=2.0, ge=0, allow_inf_nan=False)
    kappa: float = Field(default=30.0, ge=0, allow_inf_nan=False)
    detection_steps: int = Field(default=2, ge=0)
    interruption_steps: int = Field(default=1, ge=0)
    sensor_limit: int | None = Field(default=None, ge=0, description="null = unlimited")
    # the paper's intervention rules; strict, as YAML reads unquoted yes/no as booleans already
    cede_after_interruption: bool = Field(default=True, strict=True,
                                          description=_CEDE.format("it stopped one"))
    cede_after_detection: bool = Field(default=True, strict=True,
                                       description=_CEDE.format("a sensor check"))
    cut_off_crosses_fewest: bool = Field(
        default=True, strict=True,
        description="true = when the robot believes the goal cut off, its own moves cross as "
                    "few cells it believes slippery as they can; false = the earlier robot, "
                    "which then ignored what it believed")

    def to_round_params(self) -> RoundParams:
        return RoundParams(**self.model_dump())


class PlannerSettings(_Frozen):
    n_sims: int = Field(default=100, ge=1, le=10_000_000)
    max_time_s: Seconds | None = 0.5  # wall-clock bound per decision; null = n_sims only
    # worlds sampled from the robot's belief (default), its beliefs as the truth, the true map
    world_model: Literal["belief", "robot_map", "true_map"] = "belief"
    # the old name, read in stored configs (robot = robot_map); decisions.world_model maps it
    robot_knowledge: Literal["robot", "true_map"] | None = None
    explain: bool = True  # may the planner choose the explaining interventions

    @model_validator(mode="after")
    def _one_world_setting(self) -> PlannerSettings:
        if self.robot_knowledge is not None and "world_model" in self.model_fields_set:
            raise ValueError("give world_model only (robot_knowledge is its old name)")
        return self


class ConditionConfig(_Frozen):
    id: ConditionId
    label: Name  # what participants see: a neutral name, not the manipulation
    policy: PolicyName
    style: StyleName | None = None
    planner: PlannerSettings | None = None
    # The robot's answer is held back until this long after the human's move, so fast
    # policies cannot be told apart from planners by their speed.
    min_decision_time_s: Seconds | None = None

    @model_validator(mode="before")
    @classmethod
    def _planner_defaults(cls, data: Any) -> Any:
        # Planner policies always carry their settings, so the content hash does not depend on
        # whether the defaults were written out.
        if isinstance(data, dict) and data.get("policy") in PLANNER_POLICIES \
                and data.get("planner") is None:
            return {**data, "planner": {}}
        return data

    @model_validator(mode="after")
    def _policy_fields(self) -> Self:
        if problems := policy_problems(self):
            raise rules_error(problems)
        return self

    @property
    def uses_planner(self) -> bool:
        return self.policy in PLANNER_POLICIES

    @property
    def robot_action(self) -> RobotAction | None:
        """The heuristic's fixed intervention style; None for the other policies."""
        return RobotAction[self.style.upper()] if self.style is not None else None


def _ref_or_inline(value: Any) -> str:
    return "inline" if isinstance(value, dict | ConditionConfig) else "ref"


ConditionRef = Annotated[
    Annotated[str, Tag("ref")] | Annotated[ConditionConfig, Tag("inline")],
    Discriminator(_ref_or_inline),
]


class WarmupRound(_Frozen):
    """A demo or practice round: a map and a declared condition id or an inline condition."""

    map: Name
    condition: ConditionRef

    @property
    def condition_id(self) -> str:
        """The id to store and look up with ``StudyConfig.condition`` (declared or inline)."""
        return self.condition if isinstance(self.condition, str) else self.condition.id


class MapsConfig(_Frozen):
    pool: tuple[Name, ...] = Field(min_length=1)
    assignment: Literal["fixed", "random"] = "fixed"
    allow_reuse: bool = False


class CapacityConfig(_Frozen):
    """How many participants may play at once, and what happens to the next one.

    ``max_concurrent: auto`` takes the figure the server measured at start-up
    (``backend/study/capacity.py``); a number sets it by hand. Beyond it a newcomer waits on
    a holding page that lets them in when a place frees (``when_full: wait``) or is turned
    away with a "full for now" page (``refuse``), instead of every robot answering late."""

    think_time_s: float = Field(default=2.0, ge=0.2, le=60, allow_inf_nan=False,
                                description="a participant's mean pause between the robot's "
                                            "answer and their next move")
    max_concurrent: Literal["auto"] | int = "auto"
    when_full: Literal["wait", "refuse"] = "wait"
    # a participant who made no request for this long no longer counts as playing
    active_window_s: int = Field(default=120, ge=10, le=3600)

    @field_validator("max_concurrent", mode="before")
    @classmethod
    def _auto_or_count(cls, value: Any) -> Any:
        if value == "auto" or (isinstance(value, int) and not isinstance(value, bool)
                               and 1 <= value <= 100_000):
            return value
        raise ValueError(f"expected auto or a number of participants from 1 to 100000, "
                         f"got {value!r}")


class QuestionnairesConfig(_Frozen):
    pre_study: tuple[Name, ...] = ()
    post_round: tuple[Name, ...] = ()
    post_study_ranking: bool = False


class StudyConfig(_Frozen):
    slug: Slug
    title: Name
    description: str
    estimated_minutes: int = Field(ge=1, le=600)
    open: bool = True
    pilot: bool = False
    max_participants: int | None = Field(default=None, ge=1, description="null = no limit")
    active_cutoff_minutes: int = Field(default=60, ge=1)
    allow_repeat_participation: bool = False
    recruitment: RecruitmentConfig = Field(default_factory=RecruitmentConfig)
    completion: CompletionConfig
    consent: ConsentConfig
    rules: RulesConfig = Field(default_factory=RulesConfig)
    conditions: tuple[ConditionConfig, ...] = Field(min_length=1)
    rounds_per_condition: int = Field(ge=1, le=50)
    counterbalance: CounterbalanceScheme
    maps: MapsConfig
    demo: WarmupRound | None = None
    practice: tuple[WarmupRound, ...] = ()
    questionnaires: QuestionnairesConfig = Field(default_factory=QuestionnairesConfig)
    capacity: CapacityConfig = Field(default_factory=CapacityConfig)

    @model_validator(mode="after")
    def _cross_field_rules(self, info: ValidationInfo) -> Self:
        context = info.context if isinstance(info.context, dict) else {}
        problems = study_problems(self, maps=context.get("maps"),
                                  instruments=context.get("instruments"))
        if problems:
            raise rules_error(problems)
        return self

    # --- helpers ---------------------------------------------------------------------------
    @property
    def condition_ids(self) -> tuple[str, ...]:
        return tuple(c.id for c in self.conditions)

    @property
    def main_round_count(self) -> int:
        return len(self.conditions) * self.rounds_per_condition

    @property
    def instrument_ids(self) -> tuple[str, ...]:
        """Every instrument the study uses, pre-study first, each once."""
        both = (*self.questionnaires.pre_study, *self.questionnaires.post_round)
        return tuple(dict.fromkeys(both))

    @property
    def inline_conditions(self) -> tuple[ConditionConfig, ...]:
        """The demo and practice rounds' inline conditions, each id once."""
        rounds = [*([self.demo] if self.demo is not None else []), *self.practice]
        found = {r.condition.id: r.condition for r in rounds
                 if isinstance(r.condition, ConditionConfig)}
        return tuple(found.values())

    def condition(self, condition_id: str) -> ConditionConfig:
        """A declared condition, or an inline demo/practice condition, by id."""
        for c in (*self.conditions, *self.inline_conditions):
            if c.id == condition_id:
                return c
        raise NotFound(f"study {self.slug!r} has no condition {condition_id!r}",
                       code="unknown_condition",
                       detail={"study": self.slug, "condition": condition_id})

    def resolve_condition(self, ref: str | ConditionConfig) -> ConditionConfig:
        """The condition a demo/practice round refers to (a declared id or an inline one)."""
        return ref if isinstance(ref, ConditionConfig) else self.condition(ref)

    def round_params(self) -> RoundParams:
        return self.rules.to_round_params()

    def canonical_json(self) -> str:
        """The validated content as JSON with sorted keys and no spacing: same content, same
        text, whatever the file's key order, comments or spelled-out defaults."""
        return json.dumps(self.model_dump(mode="json"), sort_keys=True,
                          separators=(",", ":"), ensure_ascii=False)

    @property
    def content_hash(self) -> str:
        return hashlib.sha256(self.canonical_json().encode("utf-8")).hexdigest()


# --- loading ---------------------------------------------------------------------------------
def default_map_names() -> frozenset[str]:
    try:
        return frozenset(load_maps())
    except MapError as exc:
        raise ConfigError(f"cannot load the map library: {exc}") from None


def parse_study(text: str, source: str, *, maps: Collection[str] | None = None,
                instruments: Collection[str] | None = None) -> StudyConfig:
    """Validate one study's YAML text. ``source`` names it in error messages. ``maps`` and
    ``instruments`` are the known names (dicts work); by default the repository's map library
    and ``study_config/instruments``."""
    doc = parse_yaml(text, source)
    if doc.data is None:
        raise_problems(source, [Problem((), "the file is empty",
                                        "write the study's fields (see study_config/demo.yaml)")])
    map_names = default_map_names() if maps is None else frozenset(maps)
    instrument_ids = (frozenset(load_instruments(INSTRUMENTS_DIR)) if instruments is None
                      else frozenset(instruments))
    try:
        return StudyConfig.model_validate(
            doc.data, context={"maps": map_names, "instruments": instrument_ids})
    except ValidationError as exc:
        raise_problems(source, validation_problems(exc, StudyConfig), doc.root)


def load_study(path: PathArg, *, maps: Collection[str] | None = None,
               instruments: Collection[str] | None = None) -> StudyConfig:
    """Read and validate one study file. Instruments come from ``instruments/`` next to the
    file, or from ``study_config/instruments`` when there is no such folder."""
    p = Path(path)
    if instruments is None:
        instruments = load_instruments(_instruments_dir(p.parent))
    return parse_study(read_text(p, "study"), str(p), maps=maps, instruments=instruments)


def load_studies(directory: PathArg = STUDY_CONFIG_DIR, *, maps: Collection[str] | None = None,
                 instruments: Collection[str] | None = None) -> dict[str, StudyConfig]:
    """Every ``*.yaml``/``*.yml`` study in ``directory`` (not its subfolders) keyed by slug.
    Problems in several files are reported together."""
    folder = Path(directory)
    if not folder.is_dir():
        raise ConfigError(f"{folder}: not a directory of study files. "
                          "Fix: create it or point to the folder holding <slug>.yaml files")
    map_names = default_map_names() if maps is None else frozenset(maps)
    if instruments is None:
        instruments = load_instruments(_instruments_dir(folder))
    studies: dict[str, StudyConfig] = {}
    origin: dict[str, Path] = {}
    errors: list[str] = []
    for path in sorted([*folder.glob("*.yaml"), *folder.glob("*.yml")]):
        try:
            study = load_study(path, maps=map_names, instruments=instruments)
        except ConfigError as exc:
            errors.append(exc.message)
            continue
        if study.slug in studies:
            errors.append(f"{path}: slug: {study.slug!r} is already used by {origin[study.slug]}. "
                          "Fix: give every study its own slug")
            continue
        studies[study.slug], origin[study.slug] = study, path
    if errors:
        raise ConfigError("\n".join(errors), detail={"problems": errors})
    return studies


def _instruments_dir(folder: Path) -> Path:
    local = folder / "instruments"
    return local if local.is_dir() else INSTRUMENTS_DIR
