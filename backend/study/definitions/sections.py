"""The sections of a study configuration: one Pydantic model per block of the YAML file.

Each model checks its own fields and the rules inside it (a heuristic condition needs a
style, a redirect names only known placeholders, ...). The rules that span sections live with
``StudyConfig`` in ``study.py``; this module imports nothing of the study as a whole.
"""

from __future__ import annotations

import string
from typing import Annotated, Any, Literal, Self
from urllib.parse import quote

from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    field_validator,
    model_validator,
)

from backend.domain.actions import RobotAction
from backend.domain.rules import RoundParams
from backend.study.definitions.files import Problem, repeats, rules_error

PLANNER_POLICIES = frozenset({"bayes_pomcp", "adv_bayes_pomcp", "pomcp"})
INTERVENTION_STYLES = ("interrupt", "take_control", "interrupt_explain", "take_control_explain")

PolicyName = Literal["no_assist", "heuristic", "bayes_pomcp", "adv_bayes_pomcp", "pomcp"]
StyleName = Literal["no_assist", "interrupt", "take_control", "interrupt_explain",
                    "take_control_explain"]
REDIRECT_PLACEHOLDERS = frozenset({"completion_code", "participant_code", "recruitment_id"})
Platform = Literal["prolific", "sona", "link"]
# the ways a participation ends, each with its own page, code and redirect (``outcomes:``)
OUTCOMES = ("completed", "declined", "withdrew", "timed_out", "screened_out", "failed_checks")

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
    # where participants come from: the end pages tell them what to do there
    platform: Platform = "link"
    # true: an entry without the id parameter is refused (a Prolific or SONA study, where
    # everyone arrives with one); false: such an entry gets a place without an id
    require_participant_id: bool = Field(default=False, strict=True)
    # how ids are compared to spot a repeat visit: surrounding spaces are always trimmed;
    # "insensitive" also ignores case (Prolific ids are hex, SONA ids digits: case carries
    # nothing there), "sensitive" keeps it
    id_case: Literal["insensitive", "sensitive"] = "insensitive"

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


class _Redirecting(_Frozen):
    """An end with a code and a redirect template (see ``REDIRECT_PLACEHOLDERS``)."""

    code: str | None = None
    redirect_url: str | None = None

    @model_validator(mode="after")
    def _redirect_placeholders(self) -> Self:
        if self.redirect_url is not None and (problems := _redirect_problems(self.redirect_url)):
            raise rules_error(problems)
        return self

    def redirect_for(self, participant_code: str, recruitment_id: str | None = None) -> str | None:
        """The participant's redirect address, placeholders filled and URL-quoted."""
        return _fill(self.redirect_url, self.code or "", participant_code, recruitment_id)


class CompletionConfig(_Redirecting):
    code: Annotated[str, Field(pattern=r"^[A-Za-z0-9_-]+$", max_length=64,
                               description="letters, digits, '-' and '_'")]


class OutcomeConfig(_Redirecting):
    """One way a participation ends: the code to show (and to send back), where to send the
    participant, and the end page's text (default: what to do on the study's platform)."""

    code: Annotated[str, Field(pattern=r"^[A-Za-z0-9_-]+$", max_length=64)] | None = None
    message: Annotated[str, Field(min_length=1, max_length=2000)] | None = None


class OutcomesConfig(_Frozen):
    """The ends other than completion (which is the ``completion`` block)."""

    declined: OutcomeConfig = Field(default_factory=OutcomeConfig)
    withdrew: OutcomeConfig = Field(default_factory=OutcomeConfig)
    timed_out: OutcomeConfig = Field(default_factory=OutcomeConfig)
    # turned away by the device check, or by attention checks set to screen out
    screened_out: OutcomeConfig = Field(default_factory=OutcomeConfig)
    # the comprehension check's tries used up, or too many attention checks failed
    failed_checks: OutcomeConfig = Field(default_factory=OutcomeConfig)


def _fill(template: str | None, code: str, participant_code: str,
          recruitment_id: str | None) -> str | None:
    if template is None:
        return None
    return template.format(completion_code=quote(code, safe=""),
                           participant_code=quote(participant_code, safe=""),
                           recruitment_id=quote(recruitment_id or "", safe=""))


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
                                    "use only {completion_code}, {participant_code} and "
                                    "{recruitment_id}"))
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
    # the robot's colour on the board and beside questionnaires about it (#rrggbb)
    colour: Annotated[str, Field(pattern=r"^#[0-9a-fA-F]{6}$")] | None = None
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


Fraction = Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)]


class GeneratedMapsConfig(_Frozen):
    """Main-round maps drawn by ``backend.domain.generator`` from seeds derived from the study's
    secret (kept in the database), so no published file lists them. The defaults match the
    paper's 8x8 maps: 9 holes, 9 slippery cells, 25 fog cells, 7 human and 5 robot errors, and
    a winding safe route of 16 to 30 moves that holes and slippery ice keep the way to go
    (``bench/map_difficulty.py`` compares them)."""

    # participant: every participant plays maps of their own; study: one pool of
    # ``pool_size`` maps for everyone, assigned like a written pool
    per: Literal["participant", "study"] = "participant"
    pool_size: int | None = Field(default=None, ge=1, le=200)
    n_rows: int = Field(default=8, ge=3, le=12)
    n_cols: int = Field(default=8, ge=3, le=12)
    hole_density: Annotated[float, Field(ge=0, le=0.5, allow_inf_nan=False)] = 0.15
    slippery_density: Annotated[float, Field(ge=0, le=0.5, allow_inf_nan=False)] = 0.14
    fog_fraction: Fraction = 0.4
    n_human_errors: int = Field(default=7, ge=0, le=100)
    n_robot_errors: int = Field(default=5, ge=0, le=100)
    human_errors_in_fog: Fraction = 6 / 7
    false_negative_fraction: Fraction = 0.5
    # (lowest, highest) moves of the safe route; null scatters holes and slippery ice
    # uniformly, which gives open maps with 14-move paths on 8x8 (much easier than the paper's)
    route_length: tuple[Annotated[int, Field(ge=1, le=143)],
                        Annotated[int, Field(ge=1, le=143)]] | None = (16, 30)

    @model_validator(mode="after")
    def _pool_size_per_study(self) -> Self:
        if self.pool_size is not None and self.per != "study":
            raise rules_error([Problem(("pool_size",), "pool_size is for per: study",
                                       "remove it: with per: participant every main round "
                                       "gets a map of its own")])
        return self

    def generator_options(self) -> dict[str, Any]:
        """The keyword arguments of ``generate_map`` (everything but ``per`` and the pool)."""
        return self.model_dump(exclude={"per", "pool_size"})


class MapsConfig(_Frozen):
    # names from the map library (the shipped maps and the private folder, STUDY_MAPS_DIR);
    # empty when the maps are generated
    pool: tuple[Name, ...] = ()
    generate: GeneratedMapsConfig | None = None
    assignment: Literal["fixed", "random"] = "fixed"
    allow_reuse: bool = False
    # a study open to real participants whose main rounds use published maps gets a warning at
    # start-up (participants could look the maps up); true says that is intended (a demo)
    allow_public_maps: bool = Field(default=False, strict=True)

    @model_validator(mode="after")
    def _pool_or_generated(self) -> Self:
        if self.generate is None and not self.pool:
            raise rules_error([Problem(("pool",), "no maps for the main rounds",
                                       "list map names in maps.pool, or add maps.generate")])
        if self.generate is not None and self.pool:
            raise rules_error([Problem(("generate",), "both maps.pool and maps.generate",
                                       "keep one: a written pool or generated maps")])
        return self

    def generated_names(self, main_rounds: int) -> tuple[str, ...]:
        """The names of a per-study generated pool (``gen-1`` ...); empty otherwise."""
        g = self.generate
        if g is None or g.per != "study":
            return ()
        return tuple(f"gen-{k}" for k in range(1, (g.pool_size or main_rounds) + 1))


class CapacityConfig(_Frozen):
    """How many participants may play at once, and what happens to the next one.

    ``max_concurrent: auto`` takes the figure the server measured at start-up
    (``backend/study/decisions/capacity.py``); a number sets it by hand. Beyond it a newcomer
    waits on a holding page that lets them in when a place frees (``when_full: wait``) or is turned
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


def policy_problems(c: ConditionConfig) -> list[Problem]:
    """Which policies take a style and which a planner block."""
    styles = ", ".join(INTERVENTION_STYLES)
    problems = []
    if c.policy == "heuristic":
        if c.style is None:
            problems.append(Problem(("style",), "a heuristic condition needs a style",
                                    f"add `style:` with one of {styles}"))
        elif c.style == "no_assist":
            problems.append(Problem(("style",), "no_assist is not an intervention style",
                                    f"use one of {styles}, or `policy: no_assist` without a "
                                    "style for a robot that never intervenes"))
    elif c.style is not None:
        why = ("a robot that never intervenes has no style" if c.policy == "no_assist"
               else "a planner chooses its intervention on every turn")
        problems.append(Problem(("style",), f"{c.policy} takes no style ({why})",
                                "remove `style:`"))
    if c.planner is not None and c.policy not in PLANNER_POLICIES:
        problems.append(Problem(("planner",), f"{c.policy} takes no planner block",
                                "remove `planner:`; only bayes_pomcp, adv_bayes_pomcp and "
                                "pomcp are planners"))
    return problems
