"""The whole run's config, ``RunConfig``: its sections (env, policy, hyper, es) and the fields
of the run itself (population, selection, validation, budget, chunking, device, numerics), the
rules between them, and how a stored config is read back (``upgrade_stored``): the model that
every run stores, the API validates and the form is generated from (in this field order)."""

from __future__ import annotations

from typing import Any, Literal, Self

from pydantic import Field, model_validator

from ..environments import get_spec
from ..episode_priors import length_ratio
from ..registry import ALGORITHMS
from ..registry import describe as describe_algorithms
from .algorithm import AlgorithmName, EncodingName, ESConfig, check_selection
from .base import Strict
from .budget import auto_validation
from .env import LEGACY_ENV, EnvConfig
from .hyper import LEGACY_HYPER, HyperConfig
from .overrides import deep_merge
from .policy import PolicyConfig, check_policy_fits_env

MAX_POPULATION = 100_000
MAX_GENERATIONS = 1_000_000
Numerics = Literal["legacy", "fp32", "bf16"]
DEFAULT_TEST_CHUNK_EPISODES = 25
# What a stored config lacking these fields meant (``upgrade_stored`` reads it so).
LEGACY_RUN = {"numerics": "legacy", "test_chunk_episodes": None}


class RunConfig(Strict):
    """Everything that determines a run: same config and seed, same results, bit for bit."""

    algorithm: AlgorithmName = Field("ga", description=describe_algorithms())
    encoding: EncodingName = Field(
        "direct",
        description="'direct': the genome's parameters are the policy's weights (DNE); 'hyper': "
        "they are a hypernetwork and embeddings that generate them (HNE).",
    )
    hyper: HyperConfig = Field(
        default_factory=HyperConfig, description="The hypernetwork, when encoding is 'hyper'."
    )
    es: ESConfig = Field(
        default_factory=ESConfig, description="OpenAI-ES, when the algorithm is 'es'.")
    env: EnvConfig = Field(default_factory=EnvConfig, description="The environment.")
    policy: PolicyConfig = Field(default_factory=PolicyConfig, description="The policy network.")
    population_size: int = Field(
        64, ge=2, le=MAX_POPULATION, description="N: individuals per generation."
    )
    truncation: int = Field(
        10, ge=1, le=MAX_POPULATION,
        description="T: children pick their parent uniformly among the top T of the previous "
        "generation.",
    )
    sigma: float = Field(
        0.05, gt=0.0, le=10.0,
        description="Mutation power: std of the Gaussian noise added to every parameter.",
    )
    elite_candidates: int | None = Field(
        None, ge=1, le=MAX_POPULATION,
        description="C: the top C of each generation (plus the previous elite) are re-evaluated "
        "to choose the elite. Unset: round(sqrt(N) / 3), between 1 and 10 (Such et al.'s 10 at "
        "N = 1,000); a new run stores the value.", json_schema_extra={"unset": "auto"},
    )
    validation_episodes: int | None = Field(
        None, ge=1, le=10_000,
        description="E: episodes each elite candidate is re-evaluated on; their frames count in "
        "the budget. Unset: N x episodes_per_individual x r / (3 (C + 1)), between 3 and 30, "
        "where r is the env's measured training ÷ validation episode length (1 unmeasured), so "
        "that validation is about a quarter of a generation's frames (Such et al.'s 30 at "
        "N = 1,000); a new run stores the value.", json_schema_extra={"unset": "auto"},
    )
    episodes_per_individual: int = Field(
        1, ge=1, le=1_000, description="Episodes that make up one individual's training fitness."
    )
    test_episodes: int = Field(
        0, ge=0, le=100_000,
        description="Episodes the final elite is tested on after the run (0: no test); "
        "reported apart from the training curve and not counted in the budget.",
    )
    test_chunk_episodes: int | None = Field(
        DEFAULT_TEST_CHUNK_EPISODES, ge=1, le=100_000,
        description="Test episodes per job, so that the final test fans out across workers "
        "like the other phases (the Frostbite preset's 200 episodes: 8 jobs). None: all in "
        "one job, what a run made before this field existed did. Changes speed only, never "
        "results.",
    )
    max_generations: int = Field(
        100, ge=1, le=MAX_GENERATIONS, description="Stop after this many generations."
    )
    max_frames: int | None = Field(
        None, ge=1,
        description="Stop after the generation in which the run's training frames (validation "
        "included) reach this many; None for no frame budget.",
    )
    seed: int = Field(
        0, ge=0, le=2**63 - 1, description="The run's seed: every random draw derives from it."
    )
    chunk_size: int = Field(
        64, ge=1, le=MAX_POPULATION,
        description="Individuals per evaluation job; a generation fans out into chunks.",
    )
    validation_chunk_size: int = Field(
        2, ge=1, le=MAX_POPULATION,
        description="Elite candidates per validation job: each plays E episodes, so these "
        "chunks hold fewer genomes than population chunks and validation still fans out.",
    )
    eval_slots: int = Field(
        64, ge=1, le=4096,
        description="Episodes simulated side by side by one evaluator (batched forward). Changes "
        "speed only, never results.",
    )
    device: Literal["cpu", "cuda"] = Field(
        "cpu",
        description="Where the batched forward runs. Decoding is always on the CPU; 'cuda' "
        "needs a GPU and gives device-specific returns.",
    )
    numerics: Numerics = Field(
        "fp32",
        description="How the batched forward computes, part of every return. 'fp32': float32; "
        "a wide dense layer (the Nature-DQN's 3136x512) is one matrix-vector product per "
        "policy on weights stored output-major, 1.5x faster than 'legacy'. 'legacy': every "
        "dense layer through one batched matrix product, the only profile before this field "
        "existed; it rounds differently, so a run's returns belong to its profile. 'bf16': "
        "opt-in, the forward in bfloat16 on AMX (Intel Xeon 4th generation or later), ~1.5x "
        "faster on the Nature-DQN; it runs only on workers started with `hne worker "
        "--numerics bf16` on such a CPU, and its returns belong to CPUs with AMX.",
    )

    @model_validator(mode="after")
    def _consistent(self) -> Self:
        check_selection(self.algorithm, self.population_size, self.truncation,
                        self.elite_candidates)
        if self.numerics == "bf16" and self.device != "cpu":
            raise ValueError("numerics: 'bf16' is the CPU profile for AMX; on a GPU use 'fp32'")
        check_policy_fits_env(self.policy, self.env.id)
        return self

    @property
    def validation_split(self) -> tuple[int, int]:
        """(C, E): as set, or by the rule of ``auto_validation`` for what is unset. An
        algorithm that validates its mean (ES) has one candidate, whatever C says."""
        candidates = 1 if ALGORITHMS[self.algorithm].validates_mean else self.elite_candidates
        auto_c, auto_e = auto_validation(self.population_size, self.episodes_per_individual,
                                         candidates, length_ratio(self.env.id))
        return (candidates or auto_c, self.validation_episodes or auto_e)

    def resolved(self) -> RunConfig:
        """The config a new run stores: C and E given their values, the env's backend, and an
        env with a default episode cap given it, so that a stored run never depends on a rule
        of a later version (``from_stored`` reads a stored config as it is)."""
        c, e = self.validation_split
        env = self.env.model_copy(update={"backend": self.env.resolved_backend})
        cap = get_spec(env.id).default_episode_frames
        if env.max_episode_frames is None and cap is not None:
            env = env.model_copy(update={"max_episode_frames": cap})
        return self.model_copy(update={"elite_candidates": c, "validation_episodes": e,
                                       "env": env})

    def chunk_size_for(self, phase: str) -> int:
        """Rows (genomes with their seeds) per evaluation job in this phase; the test's rows
        are the elite's episodes cut into ``test_chunk_episodes`` (``population.test_task``),
        one a job."""
        if phase == "evaluate":
            return self.chunk_size
        if phase == "test" and self.test_chunk_episodes is not None:
            return 1
        return self.validation_chunk_size

    @property
    def policy_kind(self) -> Literal["mlp", "nature_cnn", "minatar_cnn"]:
        """The concrete policy architecture once 'auto' is resolved."""
        if self.policy.kind != "auto":
            return self.policy.kind
        return get_spec(self.env.id).policy_kind

    @classmethod
    def from_stored(cls, data: dict) -> RunConfig:
        """A config read back from the database, an elite document or a run directory."""
        return cls.model_validate(upgrade_stored(data))

    def with_overrides(self, overrides: dict) -> RunConfig:
        """A new validated config: this one with nested ``overrides`` merged in."""
        return RunConfig.model_validate(deep_merge(self.model_dump(), overrides))


def upgrade_stored(data: Any) -> Any:
    """A stored config (a run's, or an elite document's) as this version reads it: fields
    added since it was written get the values that mean what it meant then."""
    if not isinstance(data, dict):
        return data  # not a config: validation names what is wrong
    upgraded = {**{k: v for k, v in LEGACY_RUN.items() if k not in data}, **data}
    for section, legacy in (("hyper", LEGACY_HYPER), ("env", LEGACY_ENV)):
        part = data.get(section, {})
        if isinstance(part, dict):  # else validation names what is wrong
            upgraded[section] = {**{k: v for k, v in legacy.items() if k not in part}, **part}
    return upgraded
