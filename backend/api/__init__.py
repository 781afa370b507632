"""The REST API under /api/v1: one thin route module per resource."""

from fastapi import APIRouter

from ..settings import API_PREFIX
from .routes import (
    compare,
    elite_tests,
    elites,
    events,
    generations,
    lineage,
    meta,
    replays,
    runs,
    sweeps,
)

__all__ = ["API_PREFIX", "api_router"]

api_router = APIRouter(prefix=API_PREFIX)
for module in (meta, runs, sweeps, generations, lineage, elites, elite_tests, replays, compare,
               events):
    api_router.include_router(module.router)
api_router.include_router(runs.checks)
api_router.include_router(sweeps.checks)
