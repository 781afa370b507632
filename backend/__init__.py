"""HNE Lab backend (FastAPI + SQLAlchemy). Built in its own issue; nothing here yet imports the engine."""
