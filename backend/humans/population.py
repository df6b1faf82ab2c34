"""Text specifications of simulated humans, for command-line bots and experiment configs.

Grammar (whitespace is ignored, keys are case-insensitive)::

    population := spec (";" spec)*
    spec       := "static" ":" params | "dynamic" ":" params
    params     := key "=" value ("," key "=" value)*

Examples: ``static:psi=0.7,theta=beta(60,40)``, ``static:psi=1,theta=0.5,oracle=true``,
``static:psi=0.7,theta=beta(60,40),random_moves=any``, ``dynamic:psi=0.7,rule=explanations``,
``dynamic:rule=take_control+explanations,theta=beta(50,50)``.

Keys for both kinds: ``psi``, ``theta`` (``beta(a,b)``; static also takes a fixed probability),
``bonus`` (explanation bonus), ``detect`` (detect share), ``spontaneous`` (spontaneous detection
probability), ``oracle`` (plan on the true map), ``random_moves`` (``safe``, the default: random
moves avoid holes and cells believed slippery; ``any``: every legal move, the earlier
behaviour). Static needs psi and theta. Dynamic needs
``rule`` (preset names joined by ``+``), defaults to psi=0.7 (the paper's) and theta=beta(50,50),
and accepts rule overrides: ``step``, ``min``, ``max``, ``reset`` and the four rule weights by
their DynamicRules field names.
"""

from __future__ import annotations

import re
from dataclasses import asdict, dataclass
from typing import NamedTuple

from backend.domain.grid import GridMap
from backend.humans.base import HumanModel
from backend.humans.compliance import BetaSpec, Compliance
from backend.humans.dynamic import DynamicHuman, DynamicRules
from backend.humans.planner import DEFAULT_RANDOM_MOVES, RANDOM_MOVES
from backend.humans.static import StaticHuman

_BETA = re.compile(r"beta\(([^,()]+),([^,()]+)\)")
_WEIGHTS = ("take_control_penalty", "explanation_gain", "success_gain", "fall_penalty")
_COMMON = {"psi", "theta", "bonus", "detect", "spontaneous", "oracle", "random_moves"}
_RULE_KEYS = {"rule", "step", "min", "max", "reset", *_WEIGHTS}
_OVERRIDES = {"step": "step", "min": "min_count", "max": "max_count",
              "reset": "random_reset_prob", **{w: w for w in _WEIGHTS}}


@dataclass(frozen=True)
class HumanFactory:
    """Builds a fresh model per episode (dynamic models carry state, so never share one)."""

    label: str
    kind: str
    psi: float
    compliance: Compliance
    rules: DynamicRules | None = None
    explanation_bonus: float | None = None  # None: the model class's default
    detect_share: float = 0.5
    spontaneous_detect: float = 0.0
    oracle: bool = False
    random_moves: str = DEFAULT_RANDOM_MOVES

    def build(self, grid: GridMap | None = None) -> HumanModel:
        """A new model. ``grid`` is the true map, used only by ``oracle=true`` specs."""
        if self.oracle and grid is None:
            raise ValueError(f"{self.label!r} plans on the true map: pass the GridMap")
        oracle_map = grid if self.oracle else None
        if self.kind == "static":
            bonus = 0.1 if self.explanation_bonus is None else self.explanation_bonus
            return StaticHuman(self.psi, self.compliance, explanation_bonus=bonus,
                               detect_share=self.detect_share,
                               spontaneous_detect=self.spontaneous_detect,
                               oracle_map=oracle_map, random_moves=self.random_moves)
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
    if kind not in ("static", "dynamic"):
        raise ValueError(f"{text!r}: the kind must be 'static' or 'dynamic', got {kind!r}")
    if not sep or not rest:
        raise ValueError(f"{text!r}: expected '{kind}:key=value,...' after the kind")
    params = _split_params(rest, text)
    try:
        if kind == "static":
            return _static(label, params)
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
    _check_keys(params, _COMMON, "static")
    for required in ("psi", "theta"):
        if required not in params:
            raise ValueError(f"a static human needs {required}=...")
    opts = _options(params)
    return HumanFactory(
        label=label, kind="static", psi=_number(params, "psi"),
        compliance=_compliance(params["theta"], allow_fixed=True),
        explanation_bonus=opts.explanation_bonus, detect_share=opts.detect_share,
        spontaneous_detect=opts.spontaneous_detect, oracle=opts.oracle,
        random_moves=opts.random_moves)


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


def _compliance(raw: str, *, allow_fixed: bool) -> Compliance:
    match = _BETA.fullmatch(raw)
    if match:
        try:
            a, b = float(match.group(1)), float(match.group(2))
        except ValueError:
            raise ValueError(f"theta: beta parameters must be numbers, got {raw!r}") from None
        return BetaSpec(a, b)
    if not allow_fixed:
        raise ValueError(f"theta must be beta(a,b) for a dynamic human, got {raw!r}")
    try:
        value = float(raw)
    except ValueError:
        raise ValueError(f"theta must be beta(a,b) or a probability, got {raw!r}") from None
    if not 0.0 <= value <= 1.0:
        raise ValueError(f"theta must be in [0, 1], got {raw!r}")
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
