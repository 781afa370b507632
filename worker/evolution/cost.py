"""What a run will cost before it starts: episodes and frames per generation, by phase, and
from a measured speed the wall time.

Episode lengths come from ``episode_priors.json``, measured on generation 0 of each env's
default run by ``bench/episode_priors.py`` (frames per training episode, and per validation
episode of the elite candidates, who play longer in survival tasks). Speeds are not the
engine's to know: the caller passes frames per second per worker, measured on its machine
(the API takes them from its stored generations). Torch-free: the API imports it.

The figures are for generation 0. Later generations of survival tasks (CartPole, the biped)
play longer episodes as policies improve, so the generations a frame budget reaches is an
upper bound there.
"""

from __future__ import annotations

import math

from pydantic import BaseModel, Field

from .config import RunConfig
from .environments import get_spec
from .episode_priors import prior as measured_prior

UNMEASURED_FRACTION = 0.5  # an env without a prior: episodes assumed half the step limit
VALIDATION_WARNING_SHARE = 0.5


class PhaseCost(BaseModel):
    episodes: int
    frames: int


class CostEstimate(BaseModel):
    """One generation's expected cost by phase, and the whole budget's."""

    elite_candidates: int = Field(description="C, as the run will use it.")
    validation_episodes: int = Field(description="E, as the run will use it.")
    basis: str = Field(description="Where the episode lengths come from.")
    train_episode_frames: float = Field(description="Expected frames per training episode.")
    validation_episode_frames: float = Field(
        description="Expected frames per validation episode (the elite candidates').")
    evaluation: PhaseCost
    validation: PhaseCost
    test: PhaseCost = Field(description="Once, after the last generation (not in the budget).")
    generation_frames: int
    validation_share: float = Field(description="Validation's share of a generation's frames.")
    generations: int = Field(description="Generations the budget reaches (max_generations, or "
                             "fewer when max_frames stops the run first).")
    total_frames: int = Field(description="Training frames of the whole run (test excluded).")
    frames_per_second: float | None = Field(
        None, description="Measured frames per second per worker, when known.")
    workers: int | None = Field(None, description="Workers the wall times assume.")
    sharing_runs: int = Field(0, description="Other runs already queued or running (and this "
                              "request's other seeds) that share those workers: the wall "
                              "times give this run an equal share, workers ÷ (sharing + 1).")
    generation_wall_s: float | None = None
    total_wall_s: float | None = Field(None, description="Test episodes included.")
    warnings: list[str] = Field(default_factory=list)


def episode_frames(config: RunConfig) -> tuple[float, float, str]:
    """(training, validation) frames per episode and where they come from, capped by this
    config's episode limit."""
    spec = get_spec(config.env.id)
    cap = config.env.step_limit * spec.frame_skip
    prior = measured_prior(config.env.id)
    if prior is None:
        rough = UNMEASURED_FRACTION * cap
        return rough, rough, "rough: no measured episode lengths for this env"
    return (min(prior["train_episode_frames"], cap),
            min(prior["validation_episode_frames"], cap),
            "measured: generation 0 of the env's default run (bench/episode_priors.py)")


def estimate(config: RunConfig, frames_per_second: float | None = None,
             workers: int | None = None, sharing_runs: int = 0) -> CostEstimate:
    """The cost of ``config``'s generations (their generation-0 episode lengths). The queue
    interleaves the active runs' chunks, so ``sharing_runs`` other active runs leave this one
    about an equal share of the workers (a run alone was estimated at 61 s that took 387 s
    beside 7 others)."""
    c, e = config.validation_split
    train, validation, basis = episode_frames(config)
    evaluation = config.population_size * config.episodes_per_individual
    evaluation_frames = round(evaluation * train)
    validation_frames = round(c * e * validation)  # generation 0: no previous elite
    generation = evaluation_frames + validation_frames
    generations = config.max_generations
    if config.max_frames is not None:
        generations = min(generations, max(1, math.ceil(config.max_frames / max(1, generation))))
    test = PhaseCost(episodes=config.test_episodes,
                     frames=round(config.test_episodes * validation))
    share = validation_frames / generation if generation else 0.0
    found = CostEstimate(
        elite_candidates=c, validation_episodes=e, basis=basis, train_episode_frames=train,
        validation_episode_frames=validation,
        evaluation=PhaseCost(episodes=evaluation, frames=evaluation_frames),
        validation=PhaseCost(episodes=c * e, frames=validation_frames), test=test,
        generation_frames=generation, validation_share=share, generations=generations,
        total_frames=generation * generations)
    if frames_per_second and workers:
        found.frames_per_second, found.workers = frames_per_second, workers
        found.sharing_runs = sharing_runs
        speed = frames_per_second * workers / (sharing_runs + 1)
        found.generation_wall_s = generation / speed
        found.total_wall_s = (found.total_frames + test.frames) / speed
    found.warnings = _warnings(config, found)
    return found


def _warnings(config: RunConfig, found: CostEstimate) -> list[str]:
    out = []
    if found.validation_share > VALIDATION_WARNING_SHARE:
        out.append(f"validation_episodes: validation would take {found.validation_share:.0%} "
                   f"of a generation's frames ({found.elite_candidates} candidates x "
                   f"{found.validation_episodes} episodes against "
                   f"{found.evaluation.episodes} training episodes); leave elite_candidates "
                   "and validation_episodes unset to size them to the population")
    if config.max_frames is not None and config.max_frames < found.generation_frames:
        out.append(f"max_frames: {config.max_frames:,} frames do not reach one generation "
                   f"(about {found.generation_frames:,} expected); the run stops after "
                   "generation 0")
    return out
