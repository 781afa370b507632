"""Named configurations: the paper's settings on Frostbite and quick ones for classic control."""

from __future__ import annotations

from dataclasses import dataclass

from .config import RunConfig

# Table 1 of the paper (Ecoffet's settings, used there for DNE and HNE alike).
PAPER_POPULATION = 1000
PAPER_SIGMA = 0.005
PAPER_TRUNCATION = 10
PAPER_TRIALS = 1
SUCH_MAX_EPISODE_FRAMES = 20_000


@dataclass(frozen=True)
class Preset:
    name: str
    description: str
    config: RunConfig


def _frostbite(algorithm: str) -> RunConfig:
    return RunConfig.model_validate({
        "algorithm": algorithm,
        "env": {"id": "ALE/Frostbite-v5", "max_episode_frames": SUCH_MAX_EPISODE_FRAMES},
        "population_size": PAPER_POPULATION,
        "truncation": PAPER_TRUNCATION,
        "sigma": PAPER_SIGMA,
        "episodes_per_individual": PAPER_TRIALS,
        "elite_candidates": 10,
        "validation_episodes": 30,
        "test_episodes": 200,
        "max_generations": 1_000_000,
        "max_frames": 1_000_000_000,
        "chunk_size": 50,
        "eval_slots": 16,
    })


PRESETS: dict[str, Preset] = {
    p.name: p
    for p in (
        Preset("cartpole-quick", "Deep GA on CartPole-v1: solves it (475+) in about a minute.",
               RunConfig.model_validate({"env": {"id": "CartPole-v1"}, "population_size": 64,
                                         "truncation": 10, "sigma": 0.05,
                                         "max_generations": 30})),
        Preset("cartpole-rs", "Random search on CartPole-v1, the baseline for cartpole-quick.",
               RunConfig.model_validate({"algorithm": "rs", "env": {"id": "CartPole-v1"},
                                         "population_size": 64, "max_generations": 30})),
        Preset("lunarlander-ga", "Deep GA on LunarLander-v3 with a 8-64-64-4 MLP.",
               RunConfig.model_validate({"env": {"id": "LunarLander-v3"},
                                         "population_size": 256, "truncation": 20,
                                         "sigma": 0.02, "episodes_per_individual": 2,
                                         "max_generations": 200, "chunk_size": 128})),
        Preset("frostbite-paper-dne", "The paper's Table 1 on deterministic Frostbite: Deep GA, "
               "direct encoding, Nature-DQN, N=1000, sigma=0.005, T=10, 1 trial, 1B frames.",
               _frostbite("ga")),
        Preset("frostbite-paper-rs", "Random search on Frostbite with the paper's budget.",
               _frostbite("rs")),
    )
}


def get_preset(name: str) -> Preset:
    try:
        return PRESETS[name]
    except KeyError:
        raise KeyError(f"unknown preset {name!r}: known presets are {', '.join(PRESETS)}") from None


# Starting points for `hne evolve --env ID` without a preset: what works for that family.
_FAMILY_DEFAULTS: dict[str, dict] = {
    "classic_control": {"population_size": 64, "truncation": 10, "sigma": 0.05,
                        "max_generations": 50},
    "box2d": {"population_size": 256, "truncation": 20, "sigma": 0.02,
              "episodes_per_individual": 2, "max_generations": 200, "chunk_size": 128},
    "atari": {"population_size": 100, "truncation": 10, "sigma": PAPER_SIGMA,
              "validation_episodes": 10, "max_generations": 100, "chunk_size": 25,
              "eval_slots": 16, "env": {"max_episode_frames": SUCH_MAX_EPISODE_FRAMES}},
}


def defaults_for_env(env_id: str) -> dict:
    """Config overrides that suit an environment's family (population, sigma, budget)."""
    from .environments import get_spec

    defaults = dict(_FAMILY_DEFAULTS[get_spec(env_id).family])
    defaults["env"] = {"id": env_id, **defaults.get("env", {})}
    return defaults
