"""Persistence: SQLAlchemy models (``models``), engines and migrations (``engine``) and every
query the application makes (``repo``)."""
