"""The pages between the phases of a study, from its config: transition pages (before the
demo, before practice, before the main rounds, and when a new robot is met) and the
debriefing page before the completion page.

``{robot}`` in a ``new_robot`` text is the robot's label ("You will now work with Robot B").
"""

from __future__ import annotations

import string
from typing import Annotated, Self

from pydantic import Field, model_validator

from backend.study.definitions.files import Problem, rules_error
from backend.study.definitions.sections import _Frozen

Text = Annotated[str, Field(min_length=1, max_length=5000)]


class PageText(_Frozen):
    title: Annotated[str, Field(min_length=1, max_length=200)]
    text: Text


class RobotPageText(PageText):
    @model_validator(mode="after")
    def _only_robot_placeholder(self) -> Self:
        for field in ("title", "text"):
            try:
                names = {name for _, name, _, _ in string.Formatter().parse(getattr(self, field))
                         if name is not None}
            except ValueError as exc:
                raise rules_error([Problem((field,), f"has unbalanced braces ({exc})",
                                           "write {robot} for the robot's label")]) from None
            if names - {"robot"}:
                raise rules_error([Problem((field,), f"placeholder(s) {sorted(names - {'robot'})}"
                                           " are not supported", "use only {robot}")])
        return self

    def for_robot(self, label: str) -> tuple[str, str]:
        return self.title.format(robot=label), self.text.format(robot=label)


class TransitionsConfig(_Frozen):
    before_demo: PageText | None = None
    before_practice: PageText | None = None
    before_main: PageText | None = None
    new_robot: RobotPageText | None = None  # before the first main round with each robot


class DebriefConfig(PageText):
    """What the study was about, what was withheld or simulated, and whom to contact."""
