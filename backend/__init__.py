"""HNE Lab backend (FastAPI + SQLAlchemy), built in its own issue."""
