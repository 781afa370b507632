"""Alembic migrations of the backend database (a package so that they install with it)."""
