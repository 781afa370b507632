"""The run configuration: the single source of truth for every hyperparameter.

The engine, the API's validation, its OpenAPI schema and the web form all use these models.
Every field has a description, bounds and a default; unknown fields are refused, so a typo never
silently falls back to a default. Every field's description is the documentation a user reads
in the form, the OpenAPI schema and ``--help``, so the config is long; it is split by concern,
each section with the rules that resolve its unset fields and what its stored fields meant:

- ``base``: the strict model every section is, and a layer's width bound;
- ``env``, ``policy``, ``hyper``: the sections of those names;
- ``algorithm``: the algorithm's and encoding's names (the registry's), the ``es`` section and
  the selection rules;
- ``budget``: the rule for unset C and E (validation's share of a generation's frames);
- ``run``: ``RunConfig`` itself, and ``upgrade_stored``;
- ``errors``, ``overrides``: validation errors as fields and messages, and config trees merged
  before validation.

Every name is importable from here, as it was when this was one module. The config is data: it
imports only the engine's ground modules (environments, episode_priors, exceptions, registry)
and never torch, since the API validates with it.
"""

from __future__ import annotations

from .algorithm import AlgorithmName, EncodingName, ESConfig
from .base import MAX_LAYER_WIDTH, LayerWidth
from .budget import (
    AUTO_MAX_CANDIDATES,
    AUTO_MAX_VALIDATION_EPISODES,
    AUTO_MIN_VALIDATION_EPISODES,
    TRAINING_PER_VALIDATION,
    auto_validation,
)
from .env import DEFAULT_ENV_ID, LEGACY_ENV, EnvBackend, EnvConfig
from .errors import config_errors, entry_message
from .hyper import (
    DEFAULT_HYPER_FORM,
    LEGACY_HYPER,
    PAPER_HYPER_CHUNK,
    PAPER_HYPER_HIDDEN,
    PAPER_Z_DIM,
    HyperConfig,
    HyperForm,
)
from .overrides import deep_merge, set_dotted
from .policy import DEFAULT_HIDDEN_SIZES, PolicyConfig
from .run import (
    DEFAULT_TEST_CHUNK_EPISODES,
    LEGACY_RUN,
    MAX_GENERATIONS,
    MAX_POPULATION,
    Numerics,
    RunConfig,
    upgrade_stored,
)

__all__ = [
    "AUTO_MAX_CANDIDATES", "AUTO_MAX_VALIDATION_EPISODES", "AUTO_MIN_VALIDATION_EPISODES",
    "DEFAULT_ENV_ID", "DEFAULT_HIDDEN_SIZES", "DEFAULT_HYPER_FORM", "DEFAULT_TEST_CHUNK_EPISODES",
    "LEGACY_ENV", "LEGACY_HYPER", "LEGACY_RUN", "MAX_GENERATIONS", "MAX_LAYER_WIDTH",
    "MAX_POPULATION", "PAPER_HYPER_CHUNK", "PAPER_HYPER_HIDDEN", "PAPER_Z_DIM",
    "TRAINING_PER_VALIDATION", "AlgorithmName", "ESConfig", "EncodingName", "EnvBackend",
    "EnvConfig", "HyperConfig", "HyperForm", "LayerWidth", "Numerics", "PolicyConfig",
    "RunConfig", "auto_validation", "config_errors", "deep_merge", "entry_message",
    "set_dotted", "upgrade_stored",
]
