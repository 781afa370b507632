"""worker/evolution/architecture.py: the policies' layers, sizes and flat layout."""

from __future__ import annotations

import math

from tests.factories import make_atari_config, make_config
from worker.evolution.architecture import build_architecture


def test_the_nature_dqn_has_table_2s_layers_and_1_69m_weights():
    arch = build_architecture(make_atari_config())
    assert [(layer.name, layer.weight_shape, layer.stride) for layer in arch.layers] == [
        ("conv1", (32, 4, 8, 8), 4), ("conv2", (64, 32, 4, 4), 2), ("conv3", (64, 64, 3, 3), 1),
        ("dense", (3136, 512), 1), ("out", (512, 18), 1)]
    assert arch.num_params == 1_693_362 and arch.activation == "relu" and arch.discrete


def test_an_mlp_is_sized_to_its_envs_spaces_with_lecun_or_he_init():
    arch = build_architecture(make_config(env={"id": "LunarLander-v3"}))
    assert [layer.weight_shape for layer in arch.layers] == [(8, 64), (64, 64), (64, 4)]
    assert arch.num_params == 8 * 64 + 64 + 64 * 64 + 64 + 64 * 4 + 4
    assert arch.layers[0].init_std == 1 / math.sqrt(8)  # tanh hidden layers: LeCun
    relu = build_architecture(make_config(policy={"activation": "relu"}))
    assert relu.layers[0].init_std == math.sqrt(2) / math.sqrt(4)  # relu: He
    assert relu.layers[-1].init_std == 1 / math.sqrt(64)  # the output layer stays LeCun
    walker = build_architecture(make_config(env={"id": "BipedalWalker-v3"}))
    assert not walker.discrete and walker.action_size == 4


def test_the_flat_layout_tiles_the_parameter_vector_without_gaps():
    arch = build_architecture(make_atari_config())
    offsets = arch.offsets()
    assert offsets[0][0] == 0 and offsets[-1][2] == arch.num_params
    for (w0, b0, end), layer, following in zip(offsets, arch.layers, [*offsets[1:], None],
                                                strict=True):
        assert b0 - w0 == layer.weight_size and end - b0 == layer.n_out
        assert following is None or following[0] == end
    assert sum(arch.layer_sizes().values()) == arch.num_params
