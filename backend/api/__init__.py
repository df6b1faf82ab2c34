"""Thin FastAPI routes; errors are mapped to HTTP in one place."""
