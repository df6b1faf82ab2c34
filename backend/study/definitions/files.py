"""Reading study and instrument files: strict YAML, and validation errors that say how to fix them.

Both file kinds are YAML validated by Pydantic models. This module turns every failure into a
``ConfigError`` whose message has one line per problem::

    <file>: <dotted.field.path>: <problem> (line N). Fix: <what to do>

* YAML syntax errors name the line and column; duplicate keys are refused (plain PyYAML keeps
  the last one silently, which hides typos in long files).
* Pydantic errors are translated per error type; union tags that Pydantic puts into error
  locations (``items.0.likert.points``) are dropped so the path is the one written in the file.
* Model validators report cross-field rules with ``rules_error([...])``: one Pydantic error
  carrying several ``Problem``s, each with its own field path and fix.
"""

from __future__ import annotations

import difflib
import os
import types
from collections.abc import Hashable, Iterator, Sequence
from pathlib import Path
from typing import Annotated, Any, Literal, NamedTuple, NoReturn, Union, get_args, get_origin

import yaml
from pydantic import BaseModel, Tag, ValidationError
from pydantic.fields import FieldInfo
from pydantic_core import ErrorDetails, PydanticCustomError

from backend.study.errors import ConfigError

PathArg = str | os.PathLike[str]
FieldPath = tuple[str | int, ...]
RULES_ERROR = "config_rules"


class Problem(NamedTuple):
    """One thing wrong with a file: where (field path), what, and how to fix it."""

    path: FieldPath
    problem: str
    fix: str


def rules_error(problems: Sequence[Problem]) -> PydanticCustomError:
    """An error for a model validator to raise; paths are relative to the validated model."""
    summary = "; ".join(p.problem for p in problems)
    return PydanticCustomError(RULES_ERROR, "{summary}", {"summary": summary,
                                                          "problems": list(problems)})


def repeats(values: Sequence[str]) -> Iterator[tuple[int, str, int]]:
    """``(index, value, index of its first use)`` for every value that occurs again."""
    first: dict[str, int] = {}
    for i, value in enumerate(values):
        if value in first:
            yield i, value, first[value]
        first.setdefault(value, i)


def suggest(name: str, choices: Sequence[str]) -> str:
    """`` (did you mean 'X'?)`` when a close match exists, else an empty string."""
    close = difflib.get_close_matches(name, list(choices), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


# --- YAML ------------------------------------------------------------------------------------
class YamlDocument(NamedTuple):
    data: Any
    root: yaml.Node | None  # kept to find the line of a field path


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader that refuses duplicate mapping keys (merge keys ``<<`` still work)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Hashable, Any]:
        first_line: dict[Hashable, int] = {}
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue
            key = self.construct_object(key_node, deep=True)
            if not isinstance(key, Hashable):
                continue  # the base class reports unhashable keys itself
            if key in first_line:
                raise yaml.constructor.ConstructorError(
                    "while reading a mapping", node.start_mark,
                    f"found duplicate key {key!r} (first given on line {first_line[key]})",
                    key_node.start_mark)
            first_line[key] = key_node.start_mark.line + 1
        return super().construct_mapping(node, deep=deep)


def read_text(path: PathArg, what: str) -> str:
    p = Path(path)
    try:
        return p.read_text(encoding="utf-8-sig")  # tolerate a BOM from Windows editors
    except FileNotFoundError:
        raise ConfigError(f"{p}: no such {what} file. Fix: check the path",
                          code="config_missing") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{p}: not UTF-8 text ({exc.reason} at byte {exc.start}). "
                          "Fix: save the file as UTF-8") from None
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read the {what} file ({exc.strerror or exc}). "
                          "Fix: check the file's permissions") from None


def parse_yaml(text: str, source: str) -> YamlDocument:
    loader = _StrictLoader(text)
    try:
        root = loader.get_single_node()
        data = loader.construct_document(root) if root is not None else None
    except yaml.MarkedYAMLError as exc:
        raise ConfigError(_yaml_message(exc, source),
                          detail={"file": source, "problems": [_yaml_message(exc, source)]}
                          ) from None
    except yaml.YAMLError as exc:
        message = f"{source}: YAML error: {exc}. Fix: check the file's syntax"
        raise ConfigError(message, detail={"file": source, "problems": [message]}) from None
    finally:
        loader.dispose()
    return YamlDocument(data, root)


def _yaml_message(exc: yaml.MarkedYAMLError, source: str) -> str:
    mark = exc.problem_mark or exc.context_mark
    where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "unknown line"
    problem = exc.problem or "invalid YAML"
    if exc.context and "duplicate" not in problem:
        problem = f"{problem} ({exc.context})"
    if "duplicate key" in problem:
        fix = "keep one of the two entries"
    elif "'\\t'" in problem:
        fix = "indent with spaces, not tabs"
    else:
        fix = ("check indentation and quoting on this line and the one above; quote text that "
               "contains ': ' or ' #' or starts with one of { [ * & ! % @ `")
    return f"{source}: {where}: YAML syntax error: {problem}. Fix: {fix}"


def node_line(root: yaml.Node | None, path: FieldPath) -> int | None:
    """1-based line of the deepest node along ``path`` (the nearest existing ancestor)."""
    if root is None:
        return None
    node, line = root, root.start_mark.line + 1
    for part in path:
        if isinstance(node, yaml.MappingNode) and isinstance(part, str):
            for key, value in node.value:
                if isinstance(key, yaml.ScalarNode) and key.value == part:
                    node, line = value, key.start_mark.line + 1
                    break
            else:
                return line
        elif isinstance(node, yaml.SequenceNode) and isinstance(part, int) \
                and 0 <= part < len(node.value):
            node = node.value[part]
            line = node.start_mark.line + 1
        else:
            return line
    return line


# --- reporting -------------------------------------------------------------------------------
def format_problem(source: str, problem: Problem, root: yaml.Node | None = None) -> str:
    dotted = ".".join(str(p) for p in problem.path) or "(top level)"
    line = node_line(root, problem.path)
    at = f" (line {line})" if line is not None else ""
    return f"{source}: {dotted}: {problem.problem}{at}. Fix: {problem.fix}"


def raise_problems(source: str, problems: Sequence[Problem],
                   root: yaml.Node | None = None) -> NoReturn:
    lines = [format_problem(source, p, root) for p in problems]
    raise ConfigError("\n".join(lines), detail={"file": source, "problems": lines})


def validation_problems(exc: ValidationError, model: type[BaseModel]) -> list[Problem]:
    """Every error of ``exc`` (raised validating ``model``) as a Problem with a fix."""
    found: list[Problem] = []
    for err in exc.errors(include_url=False):
        path, owner, field = _resolve(model, tuple(err["loc"]))
        if err["type"] == RULES_ERROR:
            found += [Problem(path + p.path, p.problem, p.fix)
                      for p in err.get("ctx", {}).get("problems", [])]
        else:
            found.append(_describe(err, path, owner, field))
    # Pydantic adds "too short" for a list whose entries failed; the entries' errors say more
    return [p for p in found if not (p.problem.startswith("needs at least") and any(
        q.path[:len(p.path)] == p.path and len(q.path) > len(p.path) for q in found))]


def _describe(err: ErrorDetails, path: FieldPath, owner: type[BaseModel] | None,
              field: FieldInfo | None) -> Problem:
    kind, ctx, value = err["type"], err.get("ctx", {}), err.get("input")
    name = str(path[-1]) if path else "value"
    hint = f" ({field.description})" if field is not None and field.description else ""
    shown = _show(value)
    problem, fix = err["msg"], f"correct the value{hint}"
    if kind == "missing":
        problem, fix = "required field is missing", f"add `{name}:`{hint}"
    elif kind == "extra_forbidden":
        allowed = sorted(owner.model_fields) if owner is not None else []
        problem = "unknown field"
        fix = f"remove `{name}` or correct its spelling{suggest(name, allowed)}"
        if allowed:
            fix += f"; allowed here: {', '.join(allowed)}"
    elif kind == "literal_error":
        problem, fix = f"{shown} is not allowed", f"use one of {ctx.get('expected', '?')}"
    elif kind == "union_tag_invalid":
        problem = f"unknown type {ctx.get('tag')!r}"
        fix = f"set `type:` to one of {ctx.get('expected_tags', '?')}"
    elif kind == "union_tag_not_found":
        problem, fix = "the `type` field is missing", "add `type:` naming the kind of entry"
    elif kind.startswith("int_"):
        problem, fix = f"expected a whole number, got {shown}", f"write a whole number{hint}"
    elif kind.startswith("float_") or kind == "finite_number":
        problem, fix = f"expected a number, got {shown}", f"write a number{hint}"
    elif kind.startswith("bool_"):
        problem, fix = f"expected true or false, got {shown}", f"write true or false{hint}"
    elif kind == "string_type":
        problem = f"expected text, got {shown}"
        fix = "write text; put it in quotes if YAML reads it as a number, date or true/false"
    elif kind == "string_pattern_mismatch":
        problem = f"{shown} has characters that are not allowed"
        fix = f"use{hint or ' text matching ' + str(ctx.get('pattern'))}"
    elif kind == "string_too_short":
        problem, fix = "must not be empty", f"write a value{hint}"
    elif kind == "too_short":
        least = ctx.get("min_length")
        problem = f"needs at least {least} entr{'y' if least == 1 else 'ies'}"
        fix = f"add entries{hint}"
    elif kind == "too_long":
        problem, fix = f"has more than {ctx.get('max_length')} entries", "remove entries"
    elif kind in {"greater_than_equal", "greater_than", "less_than_equal", "less_than"}:
        problem, fix = f"{shown} is out of range", f"use a value that is {_bound_text(kind, ctx)}"
    elif kind in {"model_type", "model_attributes_type", "dict_type"}:
        problem = f"expected a mapping of fields, got {shown}"
        fix = ("write `field: value` lines, indented under this key" if path
               else "the file must consist of `field: value` lines")
    elif kind in {"tuple_type", "list_type"}:
        problem, fix = f"expected a list, got {shown}", "write a list: [a, b] or one '- a' per line"
    return Problem(path, problem, fix)


def _bound_text(kind: str, ctx: dict[str, Any]) -> str:
    words = {"greater_than_equal": ("ge", "at least"), "greater_than": ("gt", "greater than"),
             "less_than_equal": ("le", "at most"), "less_than": ("lt", "less than")}
    key, text = words[kind]
    return f"{text} {ctx.get(key)}"


def _show(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


# --- mapping Pydantic error locations back to the file's field paths ------------------------
def _resolve(model: type[BaseModel], loc: tuple[str | int, ...]
             ) -> tuple[FieldPath, type[BaseModel] | None, FieldInfo | None]:
    """Drop union tags from ``loc``; also return the model and field the last part names."""
    tp: Any = model
    path: list[str | int] = []
    owner: type[BaseModel] | None = None
    field: FieldInfo | None = None
    for part in loc:
        members = list(_members(tp))
        if isinstance(part, int):
            tp = next((get_args(m)[0] for m in (b for b, _ in members) if get_args(m)), None)
            path.append(part)
            owner = field = None
            continue
        tagged = next((b for b, tags in members if part in tags), None)
        if len(members) > 1 and tagged is not None:
            # a union tag Pydantic inserted (checked first: a tag may equal a field name,
            # like the item type "text"); it is not part of the file's path
            tp = tagged
            continue
        models = [b for b, _ in members if isinstance(b, type) and issubclass(b, BaseModel)]
        holder = next((m for m in models if part in m.model_fields), None)
        if holder is not None:
            owner, field = holder, holder.model_fields[part]
            tp = field.annotation
            path.append(part)
            continue
        owner = models[0] if len(models) == 1 else None
        field, tp = None, None
        path.append(part)
    return tuple(path), owner, field


def _members(tp: Any) -> Iterator[tuple[Any, set[str]]]:
    """The alternatives of a (possibly Annotated / union) type, each with the tags naming it."""
    if tp is None:
        return
    tags: set[str] = set()
    if get_origin(tp) is Annotated:
        base, *meta = get_args(tp)
        tags = {m.tag for m in meta if isinstance(m, Tag)}
        tp = base
    if get_origin(tp) in (Union, types.UnionType):
        for arg in get_args(tp):
            if arg is not type(None):
                yield from _members(arg)
        return
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        kind = tp.model_fields.get("type")  # the discriminator field of tagged item unions
        if kind is not None and get_origin(kind.annotation) is Literal:
            tags |= {str(a) for a in get_args(kind.annotation)}
    yield tp, tags
