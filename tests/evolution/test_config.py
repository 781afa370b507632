import pytest
from pydantic import ValidationError

from worker.evolution.config import RunConfig
from worker.evolution.environments import ENVIRONMENTS
from worker.evolution.presets import PRESETS, defaults_for_env, get_preset


def _error_locations(exc: ValidationError) -> list[str]:
    return [".".join(str(p) for p in e["loc"]) for e in exc.errors()]


def test_defaults_are_a_valid_cartpole_ga():
    config = RunConfig()
    assert (config.algorithm, config.env.id, config.policy_kind) == ("ga", "CartPole-v1", "mlp")


@pytest.mark.parametrize("field,value", [("population_size", 1), ("sigma", 0.0),
                                         ("sigma", -1.0), ("validation_episodes", 0),
                                         ("max_generations", 0), ("seed", -3),
                                         ("algorithm", "cma-es"), ("device", "tpu")])
def test_out_of_bounds_value_is_refused_naming_the_field(field, value):
    with pytest.raises(ValidationError) as info:
        RunConfig.model_validate({field: value})
    assert _error_locations(info.value) == [field]


def test_unknown_field_is_refused_not_ignored():
    with pytest.raises(ValidationError) as info:
        RunConfig.model_validate({"sigmaa": 0.1})
    assert _error_locations(info.value) == ["sigmaa"]


def test_unknown_environment_names_the_field_and_lists_supported_ids():
    with pytest.raises(ValidationError) as info:
        RunConfig.model_validate({"env": {"id": "gymnasium.envs:Evil"}})
    assert _error_locations(info.value) == ["env.id"]
    assert "CartPole-v1" in str(info.value)


def test_truncation_larger_than_population_is_refused():
    with pytest.raises(ValidationError, match="truncation"):
        RunConfig.model_validate({"population_size": 4, "truncation": 5})


def test_env_options_outside_the_allowlist_are_refused():
    with pytest.raises(ValidationError, match=r"options\.render_mode"):
        RunConfig.model_validate({"env": {"id": "LunarLander-v3",
                                          "options": {"render_mode": 1}}})
    with pytest.raises(ValidationError, match=r"options\.enable_wind: must be a bool"):
        RunConfig.model_validate({"env": {"id": "LunarLander-v3",
                                          "options": {"enable_wind": 3}}})
    ok = RunConfig.model_validate({"env": {"id": "LunarLander-v3",
                                           "options": {"enable_wind": True, "gravity": -9}}})
    assert ok.env.options == {"enable_wind": True, "gravity": -9}


def test_policy_must_fit_the_observation_kind():
    with pytest.raises(ValidationError, match="nature_cnn needs an Atari"):
        RunConfig.model_validate({"policy": {"kind": "nature_cnn"}})
    with pytest.raises(ValidationError, match="mlp cannot read Atari"):
        RunConfig.model_validate({"env": {"id": "ALE/Frostbite-v5"}, "policy": {"kind": "mlp"}})


def test_sticky_actions_only_on_atari():
    with pytest.raises(ValidationError, match="sticky_actions"):
        RunConfig.model_validate({"env": {"id": "CartPole-v1", "sticky_actions": True}})


def test_every_field_has_a_description():
    schema = RunConfig.model_json_schema()
    missing = []
    for name, model in [("RunConfig", schema), *schema.get("$defs", {}).items()]:
        for field, spec in model.get("properties", {}).items():
            if "description" not in spec:
                missing.append(f"{name}.{field}")
    assert missing == []


def test_paper_preset_has_table_1_values():
    config = get_preset("frostbite-paper-dne").config
    assert (config.population_size, config.sigma, config.truncation,
            config.episodes_per_individual) == (1000, 0.005, 10, 1)
    assert config.env.id == "ALE/Frostbite-v5" and config.policy_kind == "nature_cnn"
    assert not config.env.sticky_actions


def test_hne_presets_are_the_dne_preset_with_a_hypernetwork():
    dne = get_preset("frostbite-paper-dne").config
    for name in ("frostbite-paper-hne", "frostbite-hne"):
        hne = get_preset(name).config
        assert hne.encoding == "hyper" and hne.hyper.z_mutation_prob == 0.5
        assert hne.model_dump(exclude={"encoding", "hyper"}) == dne.model_dump(
            exclude={"encoding", "hyper"})
    paper = get_preset("frostbite-paper-hne").config.hyper
    assert (paper.form, paper.z_dim, paper.hidden_sizes, paper.chunk_size) == (
        "relu", 32, (128, 128), 256)  # Table 2 as published
    assert get_preset("frostbite-hne").config.hyper.form == "linear"


def test_hyper_config_bounds_name_the_field():
    with pytest.raises(ValidationError) as info:
        RunConfig.model_validate({"encoding": "hyper", "hyper": {"z_mutation_prob": 1.5}})
    assert _error_locations(info.value) == ["hyper.z_mutation_prob"]
    with pytest.raises(ValidationError) as info:
        RunConfig.model_validate({"encoding": "indirect"})
    assert _error_locations(info.value) == ["encoding"]


def test_all_presets_and_env_defaults_validate():
    assert "cartpole-quick" in PRESETS
    for env_id in ENVIRONMENTS:
        assert RunConfig.model_validate(defaults_for_env(env_id)).env.id == env_id


def test_overrides_merge_nested_fields_and_revalidate():
    config = get_preset("cartpole-quick").config.with_overrides({"env": {"id": "Acrobot-v1"},
                                                                 "seed": 9})
    assert (config.env.id, config.seed, config.population_size) == ("Acrobot-v1", 9, 64)
    with pytest.raises(ValidationError):
        config.with_overrides({"sigma": "loud"})


def test_config_json_round_trips():
    config = get_preset("frostbite-paper-rs").config
    assert RunConfig.model_validate_json(config.model_dump_json()) == config


def test_a_bad_layer_width_names_its_position():
    with pytest.raises(ValidationError) as info:
        RunConfig.model_validate({"policy": {"hidden_sizes": [64, 0]}})
    assert _error_locations(info.value) == ["policy.hidden_sizes.1"]


def test_bf16_numerics_is_a_cpu_profile_refused_on_a_gpu_at_numerics():
    assert RunConfig(numerics="bf16").numerics == "bf16"
    with pytest.raises(ValidationError, match="numerics: 'bf16' is the CPU profile for AMX"):
        RunConfig(numerics="bf16", device="cuda")
