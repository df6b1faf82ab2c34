"""Text specifications of simulated humans, for command-line bots and experiment configs.

Grammar (whitespace is ignored, keys are case-insensitive)::

    population := spec (";" spec)*
    spec       := "static" ":" params | "typed" ":" params | "dynamic" ":" params
    params     := key "=" value ("," key "=" value)*

Examples: ``static:psi=0.7,theta=beta(60,40)``, ``static:psi=1,theta=0.5,oracle=true``,
``static:psi=0.7,theta=beta(60,40),random_moves=any``, ``dynamic:psi=0.7,rule=explanations``,
``dynamic:rule=take_control+explanations,theta=beta(50,50)``,
``static:psi=0.7,theta=beta(60,40),take_control=0.1``,
``static:psi=0.7,interrupt=beta(90,10),take_control=beta(10,90)``,
``typed:preset=follows_interrupts``, ``typed:preset=never,psi=0.9``.

Common keys (typed takes all but theta): ``psi``, ``theta`` (``beta(a,b)``; static also
takes a fixed probability), ``bonus`` (explanation bonus), ``detect`` (detect share),
``spontaneous`` (spontaneous detection probability), ``oracle`` (plan on the true map),
``random_moves`` (``safe``, the default: random moves avoid holes and cells believed slippery;
``any``: every legal move, the earlier behaviour).

Static needs psi and theta. It also takes ``interrupt`` and ``take_control`` (each
``beta(a,b)`` or a fixed probability, like theta): the compliance drawn after that kind of
intervention (explained or not) instead of theta. Theta is then needed only for a kind not
given, and is refused when both are given (it would be unused). Without these keys a static
human draws exactly as before.

Typed (``typed:preset=NAME,...``) is a static human with a named per-kind compliance
(``TYPED_PRESETS`` in ``backend.humans.static``; interrupt / take_control):
``follows_interrupts`` 0.95 / 0.05 (follows interruptions, undoes take-controls),
``follows_take_control`` 0.05 / 0.95, ``never`` 0 / 0 and ``always`` 1 / 1. It needs
``preset``, defaults to psi=0.7 and bonus=0, and takes every static key but theta;
``interrupt``/``take_control`` override the preset's values. Bonus 0 keeps ``never`` and
``always`` exact: their compliance probability is 0 or 1 after every intervention, explained
or not (an explicit ``bonus`` is honoured, and then explained interventions move them). What
the probability cannot override is the shared behaviour of ``backend.humans.behaviour``: a
complier whose every other move enters a known danger goes on, and a refuser who cannot move
back after a take-control that ended in a fall moves on (counted as complying). A per-kind
factory without theta carries, as ``compliance``, the mean of the two kinds' means as one
fixed probability, for code that wants a single number; the model never draws from it.

Dynamic needs ``rule`` (preset names joined by ``+``), defaults to psi=0.7 (the paper's) and
theta=beta(50,50), and accepts rule overrides: ``step``, ``min``, ``max``, ``reset`` and the
four rule weights by their DynamicRules field names; it has no per-kind keys.
"""

from __future__ import annotations

import re
from dataclasses import asdict, dataclass
from typing import NamedTuple

from backend.domain.actions import InterventionKind
from backend.domain.grid import GridMap
from backend.humans.base import HumanModel
from backend.humans.compliance import BetaSpec, Compliance
from backend.humans.dynamic import DynamicHuman, DynamicRules
from backend.humans.planner import DEFAULT_RANDOM_MOVES, RANDOM_MOVES
from backend.humans.static import (
    KIND_NAMES,
    TYPED_DEFAULT_BONUS,
    TYPED_DEFAULT_PSI,
    TYPED_PRESETS,
    StaticHuman,
    typed_preset,
)

_BETA = re.compile(r"beta\(([^,()]+),([^,()]+)\)")
_WEIGHTS = ("take_control_penalty", "explanation_gain", "success_gain", "fall_penalty")
_COMMON = {"psi", "theta", "bonus", "detect", "spontaneous", "oracle", "random_moves"}
_KIND_KEYS = set(KIND_NAMES.values())  # interrupt, take_control
_TYPED_KEYS = (_COMMON - {"theta"}) | _KIND_KEYS | {"preset"}
_RULE_KEYS = {"rule", "step", "min", "max", "reset", *_WEIGHTS}
_OVERRIDES = {"step": "step", "min": "min_count", "max": "max_count",
              "reset": "random_reset_prob", **{w: w for w in _WEIGHTS}}


@dataclass(frozen=True)
class HumanFactory:
    """Builds a fresh model per episode (dynamic models carry state, so never share one)."""

    label: str
    kind: str  # "static", "typed" or "dynamic"
    psi: float
    # theta; when per-kind compliance covers both kinds (typed, or static without theta), a
    # fixed summary instead: the mean of the two kinds' mean compliance, for code that wants
    # one number (the model never draws from it)
    compliance: Compliance
    rules: DynamicRules | None = None
    explanation_bonus: float | None = None  # None: the model class's default
    detect_share: float = 0.5
    spontaneous_detect: float = 0.0
    oracle: bool = False
    random_moves: str = DEFAULT_RANDOM_MOVES
    interrupt: Compliance | None = None  # per-kind compliance, replacing theta for that kind
    take_control: Compliance | None = None
    preset: str | None = None  # the typed preset's name

    @property
    def by_kind(self) -> dict[InterventionKind, Compliance]:
        """The per-kind compliance given (empty for plain static and dynamic humans)."""
        given = ((InterventionKind.INTERRUPT, self.interrupt),
                 (InterventionKind.TAKE_CONTROL, self.take_control))
        return {kind: value for kind, value in given if value is not None}

    def build(self, grid: GridMap | None = None) -> HumanModel:
        """A new model. ``grid`` is the true map, used only by ``oracle=true`` specs."""
        if self.oracle and grid is None:
            raise ValueError(f"{self.label!r} plans on the true map: pass the GridMap")
        oracle_map = grid if self.oracle else None
        if self.kind in ("static", "typed"):
            bonus = 0.1 if self.explanation_bonus is None else self.explanation_bonus
            by_kind = self.by_kind
            theta = None if len(by_kind) == len(KIND_NAMES) else self.compliance
            return StaticHuman(self.psi, theta, explanation_bonus=bonus,
                               detect_share=self.detect_share,
                               spontaneous_detect=self.spontaneous_detect,
                               oracle_map=oracle_map, random_moves=self.random_moves,
                               by_kind=by_kind or None)
        assert self.rules is not None and isinstance(self.compliance, BetaSpec)
        bonus = 0.2 if self.explanation_bonus is None else self.explanation_bonus
        return DynamicHuman(self.psi, self.compliance, self.rules, explanation_bonus=bonus,
                            detect_share=self.detect_share,
                            spontaneous_detect=self.spontaneous_detect, oracle_map=oracle_map,
                            random_moves=self.random_moves)

    def __call__(self, grid: GridMap | None = None) -> HumanModel:
        return self.build(grid)

    def __str__(self) -> str:
        return self.label


def parse_population(text: str) -> list[HumanFactory]:
    """Parse one or more ``;``-separated specs. Raises ValueError saying what is wrong."""
    parts = [p for p in text.split(";") if p.strip()]
    if not parts:
        raise ValueError("empty population: expected e.g. 'static:psi=0.7,theta=beta(60,40)'")
    return [parse_human(part) for part in parts]


def parse_human(text: str) -> HumanFactory:
    """Parse a single spec such as ``static:psi=0.7,theta=beta(60,40)``."""
    label = re.sub(r"\s+", "", text)
    kind, sep, rest = label.partition(":")
    kind = kind.lower()
    if kind not in ("static", "typed", "dynamic"):
        raise ValueError(f"{text!r}: the kind must be 'static', 'typed' or 'dynamic', "
                         f"got {kind!r}")
    if not sep or not rest:
        raise ValueError(f"{text!r}: expected '{kind}:key=value,...' after the kind")
    params = _split_params(rest, text)
    try:
        if kind == "static":
            return _static(label, params)
        if kind == "typed":
            return _typed(label, params)
        return _dynamic(label, params)
    except ValueError as exc:
        raise ValueError(f"{text!r}: {exc}") from None


def _split_params(rest: str, text: str) -> dict[str, str]:
    # commas inside beta(...) are not separators
    items, depth, start = [], 0, 0
    for i, ch in enumerate(rest):
        if ch == "(":
            depth += 1
        elif ch == ")":
            depth -= 1
            if depth < 0:
                raise ValueError(f"{text!r}: unbalanced ')'")
        elif ch == "," and depth == 0:
            items.append(rest[start:i])
            start = i + 1
    if depth:
        raise ValueError(f"{text!r}: unbalanced '('")
    items.append(rest[start:])
    params: dict[str, str] = {}
    for item in items:
        key, eq, value = item.partition("=")
        key = key.lower()
        if not eq or not key or not value:
            raise ValueError(f"{text!r}: expected key=value, got {item!r}")
        if key in params:
            raise ValueError(f"{text!r}: {key!r} is given twice")
        params[key] = value.lower()
    return params


def _static(label: str, params: dict[str, str]) -> HumanFactory:
    _check_keys(params, _COMMON | _KIND_KEYS, "static")
    if "psi" not in params:
        raise ValueError("a static human needs psi=...")
    by_kind = _by_kind(params)
    both = len(by_kind) == len(KIND_NAMES)
    if "theta" not in params and not both:
        raise ValueError("a static human needs theta=... (or both interrupt=... and "
                         "take_control=...)")
    if "theta" in params and both:
        raise ValueError("theta is unused when interrupt and take_control are both given; "
                         "drop theta")
    theta = (_compliance(params["theta"], allow_fixed=True) if "theta" in params
             else _summary(by_kind))
    return _per_kind_factory(label, "static", _number(params, "psi"), theta, by_kind,
                             _options(params), None)


def _typed(label: str, params: dict[str, str]) -> HumanFactory:
    if "theta" in params:
        raise ValueError("a typed human sets its compliance per kind: use interrupt=... and "
                         "take_control=..., not theta")
    _check_keys(params, _TYPED_KEYS, "typed")
    if "preset" not in params:
        raise ValueError(f"a typed human needs preset=... ({', '.join(TYPED_PRESETS)})")
    name = params["preset"]
    by_kind = {**typed_preset(name), **_by_kind(params)}
    psi = _number(params, "psi") if "psi" in params else TYPED_DEFAULT_PSI
    opts = _options(params)
    if opts.explanation_bonus is None:
        opts = opts._replace(explanation_bonus=TYPED_DEFAULT_BONUS)
    return _per_kind_factory(label, "typed", psi, _summary(by_kind), by_kind, opts, name)


def _per_kind_factory(label: str, kind: str, psi: float, theta: Compliance,
                      by_kind: dict[InterventionKind, Compliance], opts: _Options,
                      preset: str | None) -> HumanFactory:
    return HumanFactory(
        label=label, kind=kind, psi=psi, compliance=theta,
        explanation_bonus=opts.explanation_bonus, detect_share=opts.detect_share,
        spontaneous_detect=opts.spontaneous_detect, oracle=opts.oracle,
        random_moves=opts.random_moves, interrupt=by_kind.get(InterventionKind.INTERRUPT),
        take_control=by_kind.get(InterventionKind.TAKE_CONTROL), preset=preset)


def _by_kind(params: dict[str, str]) -> dict[InterventionKind, Compliance]:
    return {kind: _compliance(params[key], allow_fixed=True, key=key)
            for kind, key in KIND_NAMES.items() if key in params}


def _summary(by_kind: dict[InterventionKind, Compliance]) -> float:
    """One fixed probability standing for a per-kind compliance: the mean of the means."""
    means = [v.mean if isinstance(v, BetaSpec) else v for v in by_kind.values()]
    return sum(means) / len(means)


def _dynamic(label: str, params: dict[str, str]) -> HumanFactory:
    _check_keys(params, _COMMON | _RULE_KEYS, "dynamic")
    if "rule" not in params:
        raise ValueError("a dynamic human needs rule=... (" + _rule_names() + ")")
    rules = _rules(params["rule"])
    overrides = {field: _number(params, key) for key, field in _OVERRIDES.items()
                 if key in params}
    if overrides:
        rules = DynamicRules(**{**asdict(rules), **overrides})
    theta = _compliance(params.get("theta", "beta(50,50)"), allow_fixed=False)
    psi = _number(params, "psi") if "psi" in params else 0.7
    opts = _options(params)
    return HumanFactory(
        label=label, kind="dynamic", psi=psi, compliance=theta, rules=rules,
        explanation_bonus=opts.explanation_bonus, detect_share=opts.detect_share,
        spontaneous_detect=opts.spontaneous_detect, oracle=opts.oracle,
        random_moves=opts.random_moves)


class _Options(NamedTuple):
    explanation_bonus: float | None
    detect_share: float
    spontaneous_detect: float
    oracle: bool
    random_moves: str


def _options(params: dict[str, str]) -> _Options:
    bonus = _number(params, "bonus") if "bonus" in params else None
    if bonus is not None and not -1.0 <= bonus <= 1.0:
        raise ValueError(f"bonus must be in [-1, 1], got {params['bonus']!r}")
    oracle = False
    if "oracle" in params:
        flag = params["oracle"]
        if flag not in ("true", "false", "1", "0", "yes", "no"):
            raise ValueError(f"oracle must be true or false, got {flag!r}")
        oracle = flag in ("true", "1", "yes")
    moves = params.get("random_moves", DEFAULT_RANDOM_MOVES)
    if moves not in RANDOM_MOVES:
        raise ValueError(f"random_moves must be {' or '.join(RANDOM_MOVES)}, got {moves!r}")
    return _Options(bonus, _unit(params, "detect", 0.5), _unit(params, "spontaneous", 0.0),
                    oracle, moves)


def _unit(params: dict[str, str], key: str, default: float) -> float:
    # check ranges at parse time, so a bad spec fails before an experiment starts
    if key not in params:
        return default
    value = _number(params, key)
    if not 0.0 <= value <= 1.0:
        raise ValueError(f"{key} must be in [0, 1], got {params[key]!r}")
    return value


def _check_keys(params: dict[str, str], allowed: set[str], kind: str) -> None:
    unknown = sorted(set(params) - allowed)
    if unknown:
        raise ValueError(f"unknown key(s) for a {kind} human: {', '.join(unknown)}; "
                         f"allowed: {', '.join(sorted(allowed))}")


def _number(params: dict[str, str], key: str) -> float:
    raw = params[key]
    try:
        value = float(raw)
    except ValueError:
        raise ValueError(f"{key} must be a number, got {raw!r}") from None
    if key == "psi" and not 0.0 <= value <= 1.0:
        raise ValueError(f"psi must be in [0, 1], got {raw!r}")
    return value


def _compliance(raw: str, *, allow_fixed: bool, key: str = "theta") -> Compliance:
    match = _BETA.fullmatch(raw)
    if match:
        try:
            a, b = float(match.group(1)), float(match.group(2))
        except ValueError:
            raise ValueError(f"{key}: beta parameters must be numbers, got {raw!r}") from None
        try:
            return BetaSpec(a, b)
        except ValueError as exc:
            raise ValueError(f"{key}: {exc}") from None
    if not allow_fixed:
        raise ValueError(f"{key} must be beta(a,b) for a dynamic human, got {raw!r}")
    try:
        value = float(raw)
    except ValueError:
        raise ValueError(f"{key} must be beta(a,b) or a probability, got {raw!r}") from None
    if not 0.0 <= value <= 1.0:
        raise ValueError(f"{key} must be in [0, 1], got {raw!r}")
    return value


def _rules(raw: str) -> DynamicRules:
    names = raw.split("+")
    if any(not n for n in names):
        raise ValueError(f"rule: empty rule name in {raw!r}")
    presets = [DynamicRules.preset(n) for n in names]
    if len(presets) == 1:
        return presets[0]
    # a combination adds the presets' weights (e.g. dislikes take-control, likes explanations)
    weights = {w: sum(getattr(p, w) for p in presets) for w in _WEIGHTS}
    return DynamicRules(**weights, name="+".join(p.name for p in presets))


def _rule_names() -> str:
    return ("dislikes_take_control|take_control, likes_explanations|explanations, "
            "outcome_driven|outcome, or several joined by '+'")
