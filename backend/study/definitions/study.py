"""The study as a whole: ``StudyConfig``, the rules that span its sections, and the order of
a participant's maps.

Each rule returns ``Problem``s with the field path, what is wrong and how to fix it, so a
researcher sees every problem of a file at once. Checks against the map library and the
instruments are skipped when those are not known (``None``).
"""

from __future__ import annotations

import hashlib
import json
import math
import random
from collections.abc import Collection, Iterator, Mapping
from typing import Self

from pydantic import Field, ValidationInfo, model_validator

from backend.domain.rules import RoundParams
from backend.study.definitions.answer_time import equal_hold_problems, search_bound_problems
from backend.study.definitions.bonus import BonusConfig
from backend.study.definitions.checks import (
    AttentionChecksConfig,
    ComprehensionConfig,
    attention_problems,
    attention_warnings,
    comprehension_problems,
)
from backend.study.definitions.counterbalance import (
    MAX_FULL_PERMUTATION_CONDITIONS,
    CounterbalanceScheme,
)
from backend.study.definitions.device import DeviceConfig
from backend.study.definitions.files import FieldPath, Problem, repeats, rules_error, suggest
from backend.study.definitions.instruments import Instrument
from backend.study.definitions.interludes import DebriefConfig, TransitionsConfig
from backend.study.definitions.map_checks import generated_problems, published_map_warnings
from backend.study.definitions.sections import (
    CapacityConfig,
    CompletionConfig,
    ConditionConfig,
    ConsentConfig,
    MapsConfig,
    Name,
    OutcomeConfig,
    OutcomesConfig,
    QuestionnairesConfig,
    RecruitmentConfig,
    RulesConfig,
    Slug,
    WarmupRound,
    _Frozen,
)
from backend.study.errors import ConfigError, NotFound


class ExclusionConfig(_Frozen):
    """What an experimenter's exclusion (admin site: status ``excluded`` with a reason) does
    to the participant's place."""

    # true: the place is freed, so someone else is recruited into the cell in their stead;
    # false: it stays taken (the sample size then counts excluded participants)
    frees_place: bool = Field(default=True, strict=True)


class StudyConfig(_Frozen):
    slug: Slug
    title: Name
    description: str
    estimated_minutes: int = Field(ge=1, le=600)
    open: bool = True
    pilot: bool = False
    # places are held only by participants who consented; pilots and bots never take one
    max_participants: int | None = Field(default=None, ge=1, description="null = no limit")
    max_per_cell: int | None = Field(default=None, ge=1, description="a cap on each "
                                     "counterbalance cell (null: max_participants only)")
    active_cutoff_minutes: int = Field(default=60, ge=1)
    # an entry that has not consented after this long ends (timed_out) and holds nothing
    entry_timeout_minutes: int = Field(default=15, ge=1, le=24 * 60)
    allow_repeat_participation: bool = False
    exclusion: ExclusionConfig = Field(default_factory=ExclusionConfig)
    recruitment: RecruitmentConfig = Field(default_factory=RecruitmentConfig)
    completion: CompletionConfig
    outcomes: OutcomesConfig = Field(default_factory=OutcomesConfig)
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
    device: DeviceConfig = Field(default_factory=DeviceConfig)
    comprehension: ComprehensionConfig | None = None
    attention_checks: AttentionChecksConfig = Field(default_factory=AttentionChecksConfig)
    transitions: TransitionsConfig = Field(default_factory=TransitionsConfig)
    debrief: DebriefConfig | None = None
    # true when participants are misled about anything (then a debriefing page is required)
    deception: bool = Field(default=False, strict=True)
    bonus: BonusConfig | None = None  # a performance bonus (export: bonus files)

    @model_validator(mode="after")
    def _cross_field_rules(self, info: ValidationInfo) -> Self:
        context = info.context if isinstance(info.context, dict) else {}
        problems = study_problems(self, maps=context.get("maps"),
                                  instruments=context.get("instruments"),
                                  definitions=context.get("instrument_definitions"),
                                  from_file=bool(context))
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
        if self.comprehension is not None:
            both = (*both, self.comprehension.instrument)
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

    def outcome(self, name: str) -> CompletionConfig | OutcomeConfig:
        """How the participation ending as ``name`` (one of ``OUTCOMES``) is shown."""
        if name == "completed":
            return self.completion
        return getattr(self.outcomes, name)  # type: ignore[no-any-return]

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



def map_order(config: StudyConfig, rng: random.Random, *, owner: str = "") -> list[str]:
    """The maps of the main rounds, one per round (``config.main_round_count`` of them).

    ``fixed`` takes the pool in its written order, ``random`` a seeded shuffle of it. Only with
    ``maps.allow_reuse`` may the pool be shorter than the rounds: it is then repeated (``random``
    reshuffles each repetition). A per-study generated pool is assigned the same way; maps
    generated per participant are named after ``owner`` (their public id) and the round.
    """
    needed = config.main_round_count
    generated = config.maps.generate
    if generated is not None and generated.per == "participant":
        return [f"{owner[:8]}-{k}" for k in range(1, needed + 1)]
    pool = list(config.maps.pool or config.maps.generated_names(needed))
    if len(pool) < needed and not config.maps.allow_reuse:
        raise ConfigError(f"study {config.slug!r}: {needed} main rounds but only {len(pool)} "
                          "maps in maps.pool and maps.allow_reuse is false")
    order: list[str] = []
    while len(order) < needed:
        batch = rng.sample(pool, len(pool)) if config.maps.assignment == "random" else pool
        order += batch
    return order[:needed]

# --- rules that span sections ------------------------------------------------------------
def study_problems(study: StudyConfig, *, maps: Collection[str] | None,
                   instruments: Collection[str] | None,
                   definitions: Mapping[str, Instrument] | None = None,
                   from_file: bool = True) -> list[Problem]:
    """``from_file`` false: a stored version read back (no validation context), which keeps
    the answer times it was accepted with (its searches are bounded at run time anyway)."""
    answer_times = _answer_time_problems(study) if from_file else []
    return [*_condition_problems(study), *_pool_problems(study, maps),
            *_warmup_problems(study, maps), *_questionnaire_problems(study, instruments),
            *_check_problems(study, instruments, definitions), *_debrief_problems(study),
            *answer_times]


def _answer_time_problems(study: StudyConfig) -> list[Problem]:
    """Equal decision time (``answer_time.py``): one hold for the main rounds, and searches
    that end a margin before it (demo and practice robots included)."""
    problems = equal_hold_problems(study.conditions)
    for i, c in enumerate(study.conditions):
        problems += search_bound_problems(("conditions", i), c)
    for where, warmup in _warmup_rounds(study):
        if isinstance(warmup.condition, ConditionConfig):
            problems += search_bound_problems((*where, "condition"), warmup.condition)
    return problems


def study_warnings(study: StudyConfig) -> list[str]:
    """What ``validate-config`` and start-up point out without refusing the file."""
    return [*attention_warnings(study.estimated_minutes, study.attention_checks),
            *published_map_warnings(study.slug, study.maps,
                                    recruiting=study.open and not study.pilot)]


def _check_problems(study: StudyConfig, instruments: Collection[str] | None,
                    definitions: Mapping[str, Instrument] | None) -> list[Problem]:
    q = study.questionnaires
    used = {name: (name in q.pre_study, name in q.post_round)
            for name in (*q.pre_study, *q.post_round)}
    problems = attention_problems(study.main_round_count, study.attention_checks, used,
                                  definitions)
    if study.comprehension is not None:
        if definitions is not None:
            problems += comprehension_problems(study.comprehension, definitions)
        elif instruments is not None and study.comprehension.instrument not in instruments:
            problems.append(Problem(("comprehension", "instrument"),
                                    f"unknown instrument {study.comprehension.instrument!r}",
                                    "add its file to instruments/"))
    return problems


def _debrief_problems(study: StudyConfig) -> list[Problem]:
    if study.debrief is not None:
        return []
    adversarial = [c.id for c in (*study.conditions, *study.inline_conditions)
                   if c.policy == "adv_bayes_pomcp"]
    if adversarial:
        return [Problem(("debrief",), f"the study includes an adversarial robot "
                        f"({', '.join(adversarial)}) but no debriefing page",
                        "add `debrief:` with a title and a text that tells participants the "
                        "robot was built to mislead them")]
    if study.deception:
        return [Problem(("debrief",), "deception: true but no debriefing page",
                        "add `debrief:` with a title and a text that explains what was "
                        "withheld or simulated")]
    return []


def _condition_problems(study: StudyConfig) -> list[Problem]:
    problems = [Problem(("conditions", i, "id"),
                        f"condition id {cid!r} is already used by conditions.{j}",
                        "give every condition its own id")
                for i, cid, j in repeats([c.id for c in study.conditions])]
    problems += [Problem(("conditions", i, "label"),
                         f"label {label!r} is already used by conditions.{j}",
                         "give every condition its own label: participants tell the robots "
                         "apart (and rank them) by it")
                 for i, label, j in repeats([c.label for c in study.conditions])]
    n = len(study.conditions)
    if study.counterbalance == "full_permutation" and n > MAX_FULL_PERMUTATION_CONDITIONS:
        problems.append(Problem(("counterbalance",),
                                f"full_permutation of {n} conditions has {math.factorial(n)} "
                                "orders, more than a study can fill",
                                "use latin_square (balanced with n or 2n orders)"))
    if study.questionnaires.post_study_ranking and n < 2:
        problems.append(Problem(("questionnaires", "post_study_ranking"),
                                "a ranking needs at least two conditions",
                                "set post_study_ranking: false or add conditions"))
    return problems


def _unknown_map(path: FieldPath, name: str, maps: Collection[str]) -> Problem:
    known = sorted(maps)
    return Problem(path, f"unknown map {name!r}{suggest(name, known)}",
                   f"use a map of the library: {', '.join(known) or 'none loaded'}")


def _pool_problems(study: StudyConfig, maps: Collection[str] | None) -> list[Problem]:
    if study.maps.generate is not None:
        return generated_problems(study.maps, study.main_round_count)
    pool = study.maps.pool
    problems = []
    if maps is not None:
        problems += [_unknown_map(("maps", "pool", i), name, maps)
                     for i, name in enumerate(pool) if name not in maps]
    problems += [Problem(("maps", "pool", i), f"map {name!r} is already listed at maps.pool.{j}",
                         "list each map once (maps.allow_reuse: true replays the pool when it "
                         "is shorter than the main rounds)")
                 for i, name, j in repeats(pool)]
    distinct, needed = len(set(pool)), study.main_round_count
    if distinct < needed and not study.maps.allow_reuse:
        problems.append(Problem(
            ("maps", "pool"),
            f"{needed} main rounds ({len(study.conditions)} conditions x "
            f"{study.rounds_per_condition} each) need {needed} different maps but the pool "
            f"has {distinct}",
            "add maps to maps.pool, lower rounds_per_condition, or set maps.allow_reuse: true"))
    return problems


def _warmup_rounds(study: StudyConfig) -> Iterator[tuple[FieldPath, WarmupRound]]:
    if study.demo is not None:
        yield ("demo",), study.demo
    for i, practice in enumerate(study.practice):
        yield ("practice", i), practice


def _warmup_problems(study: StudyConfig, maps: Collection[str] | None) -> list[Problem]:
    ids = study.condition_ids
    pool = set(study.maps.pool)
    inline: dict[str, tuple[FieldPath, object]] = {}
    problems = []
    for where, warmup in _warmup_rounds(study):
        if maps is not None and warmup.map not in maps:
            problems.append(_unknown_map((*where, "map"), warmup.map, maps))
        elif warmup.map in pool and not study.maps.allow_reuse:
            problems.append(Problem(
                (*where, "map"), f"map {warmup.map!r} is also in maps.pool, so a participant "
                                 "could play it again in a main round",
                "use a map outside maps.pool for demo and practice rounds, or set "
                "maps.allow_reuse: true"))
        ref = warmup.condition
        if isinstance(ref, str):
            if ref not in ids:
                problems.append(Problem(
                    (*where, "condition"), f"no declared condition {ref!r}{suggest(ref, ids)}",
                    f"use one of {', '.join(ids)}, or write an inline condition "
                    "(a mapping with id, label, policy, ...)"))
        elif ref.id in ids:
            problems.append(Problem(
                (*where, "condition", "id"),
                f"inline condition id {ref.id!r} is also a declared condition's id",
                "write just the id to use the declared condition, or rename the inline one"))
        elif ref.id in inline and inline[ref.id][1] != ref:
            # rounds store the condition id, so one id must mean one robot
            first = ".".join(str(p) for p in inline[ref.id][0])
            problems.append(Problem(
                (*where, "condition", "id"),
                f"inline condition {ref.id!r} differs from the one at {first}.condition",
                "give different inline conditions different ids, or make them identical"))
        else:
            inline.setdefault(ref.id, (where, ref))
    return problems


def _questionnaire_problems(study: StudyConfig,
                            instruments: Collection[str] | None) -> list[Problem]:
    problems = []
    known = sorted(instruments) if instruments is not None else []
    q = study.questionnaires
    for field, names in (("pre_study", q.pre_study), ("post_round", q.post_round)):
        if instruments is not None:
            problems += [Problem(("questionnaires", field, i),
                                 f"unknown instrument {name!r}{suggest(name, known)}",
                                 f"use one of {', '.join(known) or 'none loaded'}, or add "
                                 f"instruments/{name}.yaml")
                         for i, name in enumerate(names) if name not in instruments]
        problems += [Problem(("questionnaires", field, i),
                             f"instrument {name!r} is already listed at "
                             f"questionnaires.{field}.{j}", "list each instrument once")
                     for i, name, j in repeats(names)]
    return problems
