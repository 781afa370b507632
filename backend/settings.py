"""The backend's one settings object, read from environment variables and ``.env``."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

API_PREFIX = "/api/v1"  # every REST route lives under it; the dashboard is served at /
DEFAULT_DATA_DIR = Path("data")
DEFAULT_MAX_POPULATION = 10_000
DEFAULT_MAX_GENERATIONS = 1_000_000  # the paper presets run to 1B frames, not generations
DEFAULT_MAX_REQUEST_BYTES = 1024 * 1024
DEFAULT_MAX_REPEATS = 50
DEFAULT_MAX_SWEEP_RUNS = 1_000
DEFAULT_MAX_REPLAY_EPISODES = 100
DEFAULT_MAX_STREAMS = 500
DEFAULT_FRONTEND_DIR = Path(__file__).resolve().parents[1] / "frontend"


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_file=".env", extra="ignore", populate_by_name=True)

    database_url: str | None = Field(
        None, description="SQLAlchemy URL; default: a SQLite file under data_dir.")
    redis_url: str | None = Field(
        None, description="The job queue's Redis; unset: runs wait for a worker's reconciler.")
    data_dir: Path = Field(DEFAULT_DATA_DIR, validation_alias="HNE_DATA_DIR",
                           description="Where the embedded defaults keep their files.")
    api_token: str | None = Field(None, validation_alias="HNE_API_TOKEN",
                                  description="When set, every write needs this bearer token.")
    read_token_required: bool = Field(
        False, validation_alias="HNE_READ_TOKEN_REQUIRED",
        description="Reads need the token too (only with HNE_API_TOKEN).")
    cors_origins: list[str] = Field(default_factory=list, validation_alias="HNE_CORS_ORIGINS",
                                    description="Origins allowed to call the API from a browser.")
    max_population: int = Field(DEFAULT_MAX_POPULATION, validation_alias="HNE_MAX_POPULATION")
    max_generations: int = Field(DEFAULT_MAX_GENERATIONS, validation_alias="HNE_MAX_GENERATIONS")
    max_repeats: int = Field(DEFAULT_MAX_REPEATS, validation_alias="HNE_MAX_REPEATS")
    max_sweep_runs: int = Field(DEFAULT_MAX_SWEEP_RUNS, validation_alias="HNE_MAX_SWEEP_RUNS",
                                description="The most runs one sweep may make (points × seeds).")
    max_request_bytes: int = Field(DEFAULT_MAX_REQUEST_BYTES,
                                   validation_alias="HNE_MAX_REQUEST_BYTES")
    max_replay_episodes: int = Field(DEFAULT_MAX_REPLAY_EPISODES,
                                     validation_alias="HNE_MAX_REPLAY_EPISODES")
    max_streams: int = Field(
        DEFAULT_MAX_STREAMS, ge=1, validation_alias="HNE_MAX_STREAMS",
        description="Live streams (Server-Sent Events) one API process keeps open at once; "
        "one more is answered 503 with Retry-After, and the dashboard polls instead.")
    webhook_url: str | None = Field(
        None, validation_alias="HNE_WEBHOOK_URL",
        description="When set, a JSON POST here as each run ends (completed, failed or "
        "cancelled): backend/webhooks.py. Workers and the API need the same value.")
    migrate_on_start: bool = Field(True, validation_alias="HNE_MIGRATE_ON_START")
    eval_lanes: int | None = Field(
        None, ge=1, le=2, validation_alias="HNE_EVAL_LANES",
        description="Workers: lanes of an Atari evaluation. 2 overlaps one lane's forward with "
        "the other's emulation and needs about two cores per worker; 1 suits a machine with "
        "as many workers as cores. Unset: 2 when the machine has at least two cores per "
        "worker (hne up sets it for its workers), else 1. Speed only, never results.")
    frontend_dir: Path | None = Field(
        DEFAULT_FRONTEND_DIR, validation_alias="HNE_FRONTEND_DIR",
        description="The dashboard's static files, served at /; empty: serve the API only.")

    @property
    def resolved_database_url(self) -> str:
        if self.database_url:
            return self.database_url
        return f"sqlite:///{(self.data_dir / 'hne.db').as_posix()}"


@lru_cache
def get_settings() -> Settings:
    return Settings()
