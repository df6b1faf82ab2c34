"""Errors raised by the domain layer.

DomainError
├── MapError            a map is malformed or unusable (names the source, line and problem)
└── IllegalActionError  a proposed human action is not allowed in the current state
"""

from __future__ import annotations


class DomainError(Exception):
    """Base class for every error the domain layer raises."""


class MapError(DomainError):
    """A map definition is invalid. ``source`` and ``line`` locate the problem when known."""

    def __init__(self, problem: str, *, source: str = "<map>", line: int | None = None) -> None:
        self.problem = problem
        self.source = source
        self.line = line
        where = f"{source}:{line}" if line is not None else source
        super().__init__(f"{where}: {problem}")


class IllegalActionError(DomainError):
    """The human proposed an action the rules do not allow right now."""
