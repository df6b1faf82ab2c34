"""The studies page's summary of one study: what each condition's robot is, the places per
counterbalance cell against a target that adds up to ``max_participants``, where people
drop out (``dashboard_phases``), the bots' results, and what the recruitment-link builder
needs.

Counts toward targets are real participants only (never pilots or bots) who hold a place:
consented and in the study (seen within the activity cut-off), completed, and excluded when
the study's exclusions keep the place.
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import UTC, datetime, timedelta

from sqlalchemy.orm import Session

from backend.db import admin_repo, dashboard_queries
from backend.study.administration.dashboard_phases import IN_STUDY, PhaseSummary, phase_summary
from backend.study.definitions import StudyConfig
from backend.study.definitions.counterbalance import condition_orders
from backend.study.definitions.map_checks import published_map_warnings
from backend.study.definitions.sections import ConditionConfig
from backend.study.participation.recruitment import Recruitment, recruitment

CONSENTED_IN_STUDY = ("consented", "playing", "post_study")


def holds_place(status: str, recent: bool, config: StudyConfig) -> bool:
    """Whether a real participant with this status counts toward the targets."""
    if status == "completed":
        return True
    if status == "excluded":
        return not config.exclusion.frees_place
    return status in CONSENTED_IN_STUDY and recent


# --- targets ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Targets:
    """How many places the study fills and how they split over the cells: ``high`` in
    ``cells_high`` cells, ``low`` in the others (the same when the split is even)."""

    total: int
    cells: int
    high: int
    low: int
    cells_high: int
    cap: int | None  # the config's max_per_cell
    set_by_admin: bool  # an admin's target_per_cell, which wins over the config
    notes: tuple[str, ...]

    @property
    def split(self) -> str:
        """E.g. "28 in all: 4 cells of 5, 2 of 4"."""
        def cells(n: int) -> str:
            return f"{n} cell{'' if n == 1 else 's'}"
        if self.high == self.low:
            return f"{self.total} in all: {cells(self.cells)} of {self.high}"
        return (f"{self.total} in all: {cells(self.cells_high)} of {self.high}, "
                f"{self.cells - self.cells_high} of {self.low}")

    @property
    def per_cell(self) -> str:
        return str(self.high) if self.high == self.low else f"{self.low}–{self.high}"


def cell_targets(config: StudyConfig, cells: int, admin_target: int | None) -> Targets | None:
    """The targets that add up: ``max_participants`` split as evenly as the cells allow
    (28 over 6 cells: 4 of 5 and 2 of 4, never 6 x 5 = 30), each cell at most
    ``max_per_cell``; an admin's per-cell target replaces the split. None: no target."""
    cap, limit = config.max_per_cell, config.max_participants
    notes: list[str] = []
    if admin_target is not None:
        total, low, extra = admin_target * cells, admin_target, 0
        if limit is not None and total > limit:
            notes.append(f"max_participants ({limit}) ends recruitment before every cell "
                         f"reaches {admin_target}")
    elif limit is not None:
        total = limit if cap is None else min(limit, cap * cells)
        if total < limit:
            notes.append(f"max_per_cell ({cap}) x {cells} cells = {total} places, fewer "
                         f"than max_participants ({limit})")
        low, extra = divmod(total, cells)
    elif cap is not None:
        total, low, extra = cap * cells, cap, 0
    else:
        return None
    return Targets(total=total, cells=cells, high=low + (1 if extra else 0), low=low,
                   cells_high=extra or cells, cap=cap, set_by_admin=admin_target is not None,
                   notes=tuple(notes))


# --- conditions -------------------------------------------------------------------------------
POLICY_WORDS = {
    "no_assist": "never steps in",
    "heuristic": "fixed rule (the heuristic robot)",
    "bayes_pomcp": "Bayes-POMCP planner: learns how often the participant follows it",
    "adv_bayes_pomcp": "adversarial Bayes-POMCP planner: built to mislead",
    "pomcp": "POMCP planner without a model of the participant",
}
WORLD_WORDS = {"belief": "worlds sampled from its belief", "robot_map": "its beliefs as the "
               "truth", "true_map": "the true map"}


@dataclass(frozen=True)
class ConditionInfo:
    """A condition's label (what participants see) and the robot behind it."""

    id: str
    label: str
    colour: str | None
    policy: str
    policy_words: str
    style: str | None  # the heuristic's intervention style
    explains: bool  # gives reasons with its interventions
    planner: str | None  # the planner's settings in words
    answer_time_s: float | None  # the common answer time (min_decision_time_s)
    warmup: bool  # a demo or practice robot, not a condition of the design


def _explains(c: ConditionConfig) -> bool:
    if c.style is not None:
        return c.style.endswith("_explain")
    return c.planner is not None and c.planner.explain


def _planner_words(c: ConditionConfig) -> str | None:
    p = c.planner
    if p is None:
        return None
    world = WORLD_WORDS.get(p.world_model, p.world_model)
    time = f", at most {p.max_time_s:g} s" if p.max_time_s is not None else ""
    return f"{p.n_sims} simulations{time}, {world}"


def describe_conditions(config: StudyConfig) -> tuple[ConditionInfo, ...]:
    """The design's conditions, then the demo and practice robots."""
    def info(c: ConditionConfig, warmup: bool) -> ConditionInfo:
        return ConditionInfo(id=c.id, label=c.label, colour=c.colour, policy=c.policy,
                             policy_words=POLICY_WORDS.get(c.policy, c.policy), style=c.style,
                             explains=_explains(c), planner=_planner_words(c),
                             answer_time_s=c.min_decision_time_s, warmup=warmup)
    return (*(info(c, False) for c in config.conditions),
            *(info(c, True) for c in config.inline_conditions))


# --- bots -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class BotCondition:
    condition_id: str
    label: str
    rounds: int  # finished main rounds
    goal_rate: float | None
    interventions_per_turn: float | None  # all interventions over all turns
    mean_score: float | None


@dataclass(frozen=True)
class BotResults:
    conditions: tuple[BotCondition, ...]
    completed: int
    ended: int  # declined, withdrawn, timed out, screened out, failed the checks, excluded
    in_study: int

    @property
    def participants(self) -> int:
        return self.completed + self.ended + self.in_study


def bot_results(session: Session, config: StudyConfig) -> BotResults:
    """The bots' main rounds per condition (bots are never in the cell counts)."""
    labels = {c.id: c.label for c in config.conditions}
    found = {r.condition_id: r for r in dashboard_queries.bot_main_rounds(session, config.slug)}
    order = [*config.condition_ids, *sorted(set(found) - set(config.condition_ids))]
    rows = []
    for cid in order:
        r = found.get(cid)
        rows.append(BotCondition(
            condition_id=cid, label=labels.get(cid, cid), rounds=r.rounds if r else 0,
            goal_rate=r.goals / r.rounds if r and r.rounds else None,
            interventions_per_turn=r.interventions / r.turns if r and r.turns else None,
            mean_score=r.mean_score if r else None))
    statuses = dashboard_queries.bot_statuses(session, config.slug)
    completed = statuses.get("completed", 0)
    in_study = sum(statuses.get(s, 0) for s in IN_STUDY)
    return BotResults(conditions=tuple(rows), completed=completed, in_study=in_study,
                      ended=sum(statuses.values()) - completed - in_study)


# --- the study's card -------------------------------------------------------------------------
@dataclass(frozen=True)
class CellSummary:
    """One counterbalance cell: real participants only (no pilots, no bots)."""

    index: int
    order: tuple[str, ...]  # condition labels in the order played
    condition_ids: tuple[str, ...]
    held: int  # places held: what counts toward the target
    completed: int
    active: int  # in the study and seen within the study's active cutoff
    ended: int  # declined, withdrawn, timed out, excluded, ... or idle past the cutoff
    excluded: int


@dataclass(frozen=True)
class LinkSpec:
    """What the recruitment-link builder needs from the config (the page adds the address)."""

    platform: str
    params: tuple[str, ...]
    id_param: str | None


@dataclass(frozen=True)
class StudySummary:
    slug: str
    title: str
    recruitment: Recruitment
    targets: Targets | None
    cells: tuple[CellSummary, ...]
    pilots: int
    bots: int
    conditions: tuple[ConditionInfo, ...]
    phases: tuple[PhaseSummary, ...]
    bot_results: BotResults
    link: LinkSpec
    exclusion_frees_place: bool
    # published main-round maps while open to real participants (docs: "Keeping maps secret")
    map_warnings: tuple[str, ...] = ()

    @property
    def target_per_cell(self) -> int | None:
        """The largest per-cell target (older callers read one number)."""
        return self.targets.high if self.targets is not None else None

    @property
    def held(self) -> int:
        return sum(c.held for c in self.cells)

    @property
    def completed(self) -> int:
        return sum(c.completed for c in self.cells)

    @property
    def active(self) -> int:
        return sum(c.active for c in self.cells)

    @property
    def ended(self) -> int:
        return sum(c.ended for c in self.cells)


def _cells(session: Session, config: StudyConfig, orders: list[tuple[str, ...]],
           since: datetime) -> tuple[tuple[CellSummary, ...], int, int]:
    labels = {c.id: c.label for c in config.conditions}
    names = ("held", "completed", "active", "ended", "excluded")
    tally: dict[int, dict[str, int]] = {i: dict.fromkeys(names, 0) for i in range(len(orders))}
    pilots = bots = 0
    for row in admin_repo.cell_status_counts(session, config.slug, since):
        if row.is_bot:
            bots += row.count
            continue
        if row.is_pilot:
            pilots += row.count
            continue
        counts = tally.setdefault(row.cell, dict.fromkeys(names, 0))
        column = ("completed" if row.status == "completed"
                  else "active" if row.status in IN_STUDY and row.recent else "ended")
        counts[column] += row.count
        counts["held"] += row.count if holds_place(row.status, row.recent, config) else 0
        counts["excluded"] += row.count if row.status == "excluded" else 0
    cells = []
    for i, counts in sorted(tally.items()):
        ids = orders[i] if i < len(orders) else ()
        cells.append(CellSummary(
            index=i, condition_ids=ids, order=tuple(labels.get(c, c) for c in ids)
            if i < len(orders) else ("(from an earlier study version)",), **counts))
    return tuple(cells), pilots, bots


def study_summary(session: Session, config: StudyConfig,
                  now: datetime | None = None) -> StudySummary:
    now = now or datetime.now(UTC)
    orders = [tuple(o) for o in condition_orders(config.counterbalance,
                                                 list(config.condition_ids))]
    since = now - timedelta(minutes=config.active_cutoff_minutes)
    cells, pilots, bots = _cells(session, config, orders, since)
    switches = recruitment(session, config.slug, config_open=config.open,
                           config_pilot=config.pilot)
    r = config.recruitment
    return StudySummary(
        slug=config.slug, title=config.title, recruitment=switches,
        targets=cell_targets(config, len(orders), switches.target_per_cell), cells=cells,
        pilots=pilots, bots=bots, conditions=describe_conditions(config),
        phases=phase_summary(session, config), bot_results=bot_results(session, config),
        link=LinkSpec(platform=r.platform, params=r.params, id_param=r.participant_id_param),
        exclusion_frees_place=config.exclusion.frees_place,
        map_warnings=tuple(published_map_warnings(
            config.slug, config.maps, recruiting=switches.is_open and not switches.is_pilot)))
