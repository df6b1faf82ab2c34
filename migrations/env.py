"""Alembic environment: the URL comes from the caller (``backend.db.engine.migrate``) or, on
the command line, from STUDY_DATABASE_URL / the settings default."""

from __future__ import annotations

from alembic import context

from backend.db.engine import make_engine, normalise_url
from backend.db.models import Base

config = context.config
url = config.attributes.get("database_url")
if url is None:
    from backend.settings import get_settings

    url = normalise_url(get_settings().database_url)

engine = make_engine(url)
with engine.connect() as connection:
    context.configure(connection=connection, target_metadata=Base.metadata,
                      render_as_batch=connection.dialect.name == "sqlite")
    with context.begin_transaction():
        context.run_migrations()
    connection.commit()
engine.dispose()
