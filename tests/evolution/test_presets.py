"""worker/evolution/presets.py: what each preset is, and how it splits its frames."""

from __future__ import annotations

import pytest

from worker.evolution.presets import PRESETS, defaults_for_env, get_preset


def test_every_preset_states_its_validation_split_from_the_cost_estimate():
    for preset in PRESETS.values():
        split = preset.validation_split
        c, e = preset.config.validation_split
        assert split.startswith(f"Validation: C = {c} candidates x E = {e} episodes"), split
        assert ("unset: sized to N" in split) == (preset.config.elite_candidates is None)


def test_the_paper_presets_keep_such_et_als_candidates_and_episodes():
    for name in ("frostbite-paper-dne", "frostbite-paper-hne", "frostbite-hne",
                 "frostbite-paper-rs"):
        config = get_preset(name).config
        assert (config.elite_candidates, config.validation_episodes) == (10, 30)
        assert config.population_size == 1000


def test_an_unknown_preset_lists_the_known_ones():
    with pytest.raises(KeyError, match="known presets are cartpole-quick"):
        get_preset("nope")


def test_env_defaults_follow_the_family_and_name_the_env():
    atari = defaults_for_env("ALE/Pong-v5")
    assert atari["env"]["id"] == "ALE/Pong-v5" and atari["env"]["max_episode_frames"] == 20_000
    assert "validation_episodes" not in atari  # sized to N when the run is made
    box2d = defaults_for_env("LunarLander-v3")
    assert (box2d["population_size"], box2d["episodes_per_individual"]) == (256, 2)
