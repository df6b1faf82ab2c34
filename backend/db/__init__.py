"""SQLAlchemy models and every database query."""
