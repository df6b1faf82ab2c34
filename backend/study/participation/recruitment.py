"""Whether a study takes new participants now, and whether they are pilots: the admin's
switches where an admin has set them, else the study file's ``open`` and ``pilot``.

Read at every entry (``flow.enter``) and shown on the dashboard; the admin site sets them
(``administration.service.set_recruitment``).
"""

from __future__ import annotations

from dataclasses import dataclass

from sqlalchemy.orm import Session

from backend.db import admin_repo


@dataclass(frozen=True)
class Recruitment:
    """Whether a study takes new participants and marks them as pilots."""

    is_open: bool
    is_pilot: bool
    target_per_cell: int | None


def recruitment(session: Session, slug: str, *, config_open: bool,
                config_pilot: bool) -> Recruitment:
    """The admin's switches if set, else the config file's values."""
    row = admin_repo.study_setting(session, slug)
    if row is None:
        return Recruitment(is_open=config_open, is_pilot=config_pilot, target_per_cell=None)
    return Recruitment(is_open=row.is_open, is_pilot=row.is_pilot,
                       target_per_cell=row.target_per_cell)
