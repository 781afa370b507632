"""What a policy does with its inputs before any evolution: the figures that showed HNE's
initial Nature-DQNs press one button whatever the screen (docs/RESULTS.md).

Three per-policy figures, all pure functions of the weights and a few observations:
- per layer, how alike the layer's chunks of ``chunk`` weights are (the mean correlation over
  pairs of chunks; independently drawn weights give 0, relu hypernetworks about 0.5);
- per layer, the mean absolute pre-activation on the observations (DNE's init gives 0.3-0.5;
  far above 1, tanh saturates and the layer reads the same whatever the input);
- the distinct actions picked over the observations (1: a single-action policy);
- per layer, how far one mutation moves the policy, for a DNE-equivalent step (sigma on the
  weights themselves) and each HNE target (``mutation_steps``, mutation_scale.py).
The paper's authors checked such things by hand ("weights on average in the hundreds"); every
run gets them for generation 0 (``initial_policies``), shown on its run page.
"""

from __future__ import annotations

import math
import statistics
from dataclasses import dataclass

import numpy as np
import torch

from .architecture import PolicyArchitecture
from .config import EnvConfig, Numerics
from .envs import make_env
from .evaluation import Evaluator
from .genome import Genome
from .hyper_layout import HyperLayout
from .mutation_scale import layer_steps, target_sigmas
from .observation_norm import ObservationNorm, ObservationStats
from .policies import CONV_BLOCK, PolicyBatch
from .reports import InitialPolicies, LayerProbe, LayerStep, MutationSteps
from .seeding import PURPOSE_DIAGNOSTICS, derive_seed, env_seed

PROBED_POLICIES = 12  # the first policies of generation 0 that a run probes
PROBE_OBSERVATIONS = 32
PROBE_EVERY = 4  # keep every 4th observation of the random-action play
STEP_CHILDREN = 4  # the first parents of generation 0 mutated once per kind


@dataclass(frozen=True)
class PolicyProbe:
    """One policy's figures (per-layer lists run first layer to last)."""

    chunk_correlation: list[float]  # NaN for a layer of fewer than two chunks
    mean_abs_preactivation: list[float]
    distinct_actions: int | None  # None for continuous actions
    output_ratio: float  # outputs' spread across observations ÷ across actions


def chunk_correlation(weights: torch.Tensor, size: int) -> float:
    """Mean Pearson correlation over all pairs of the tensor's whole ``size``-weight chunks."""
    n = weights.numel() // size
    if n < 2 or size < 2:
        return math.nan
    chunks = weights[: n * size].reshape(n, size).double()
    chunks = chunks - chunks.mean(1, keepdim=True)
    norms = chunks.norm(dim=1, keepdim=True)
    chunks = chunks / torch.where(norms > 0, norms, torch.ones_like(norms))
    # The sum over all pairs of the correlation matrix, without the (n, n) matrix itself: a
    # Nature-DQN's dense layer has 6,272 chunks of 256 weights.
    total = chunks.sum(0)
    return float((total @ total - (chunks * chunks).sum()) / (n * (n - 1)))


def probe(architecture: PolicyArchitecture, params: torch.Tensor, observations: np.ndarray,
          chunk: int, numerics: Numerics = "fp32",
          observation_norm: ObservationNorm | None = None) -> PolicyProbe:
    """Show one policy (its flat weights) every observation and measure it; through the
    normaliser generation 0 reads them with, if the run normalises them."""
    # The observations go through in full blocks of copies of the policy (the last padded
    # with its last observation): under fp32 and bf16 a row's bits do not depend on the rows
    # beside it (policies.py), and one observation at a time padded every conv to a whole
    # block (12 s for two Nature-DQNs under load, 8x the work). 'legacy' batches round by
    # their size, so there each observation still goes alone.
    rows = 1 if numerics == "legacy" else min(CONV_BLOCK, len(observations))
    policy = PolicyBatch(architecture, rows, torch.device("cpu"), numerics=numerics,
                         observation_norm=observation_norm)
    for row in range(rows):
        policy.set_row(row, params)
    actions: list[int] = []
    blocks: list[list[torch.Tensor]] = []
    for start in range(0, len(observations), rows):
        block = observations[start:start + rows]
        live = len(block)
        if live < rows:  # the forward takes a full batch
            block = np.concatenate([block, np.repeat(block[-1:], rows - live, axis=0)])
        pre: list[torch.Tensor] = []
        out = policy.forward(block, pre)
        actions.extend(int(a) for a in out.argmax(dim=1)[:live])
        blocks.append([p.reshape(rows, -1)[:live] for p in pre])
    per_layer = [torch.cat([block[i] for block in blocks]) for i in range(len(blocks[0]))]
    output = per_layer[-1]  # (observations, actions)
    across_actions = float(output.mean(dim=0).std()) if output.shape[1] > 1 else 0.0
    spread = float(output.std(dim=0).mean())
    return PolicyProbe(
        chunk_correlation=[chunk_correlation(params[w0:b0], chunk)
                           for w0, b0, _ in architecture.offsets()],
        mean_abs_preactivation=[float(p.abs().mean()) for p in per_layer],
        distinct_actions=len(set(actions)) if architecture.discrete else None,
        output_ratio=spread / across_actions if across_actions > 0 else math.inf,
    )


def observations(config: EnvConfig, seed: int, count: int, every: int = PROBE_EVERY
                 ) -> np.ndarray:
    """``count`` observations from random-action play (env and action draws seeded by
    ``seed``), every ``every``-th step, resetting when episodes end. Atari screens come from
    the gymnasium wrappers whatever the run's backend: the probe describes the initial
    policies, and both backends preprocess frames the same way (cv2's INTER_AREA resize)."""
    env = make_env(config)
    env.action_space.seed(seed)
    try:
        obs, _ = env.reset(seed=seed)
        kept, t = [], 0
        while len(kept) < count:
            obs, _, terminated, truncated, _ = env.step(env.action_space.sample())
            if t % every == 0:
                kept.append(np.asarray(obs))
            if terminated or truncated:
                obs, _ = env.reset()
            t += 1
    finally:
        env.close()
    return np.stack(kept)


def _median(values: list[float]) -> float | None:
    finite = [v for v in values if not math.isnan(v)]
    return statistics.median(finite) if finite else None


def initial_policies(evaluator: Evaluator, genomes: list[Genome], run_seed: int,
                     count: int = PROBE_OBSERVATIONS) -> InitialPolicies:
    """Probe the first ``PROBED_POLICIES`` of generation 0 on ``count`` observations of the
    run's env; per-layer medians over them. Chunks are the size an HNE genome of this config
    would generate (so DNE and HNE runs of one policy compare), and every draw derives from
    the run's seed: the figures are part of the run's result, the same on any worker."""
    config = evaluator.config
    arch = evaluator.architecture
    chunk = HyperLayout(arch, config.hyper).chunk_size
    screens = observations(config.env, env_seed(run_seed, PURPOSE_DIAGNOSTICS), count)
    probed = genomes[:PROBED_POLICIES]
    params = evaluator.decoder.policy_params(probed)
    norm = None if config.policy.observation_norm == "none" else ObservationStats.empty(
        math.prod(arch.observation_shape)).normaliser()  # generation 0's: mean 0, std 1
    found = [probe(arch, params[i], screens, chunk, config.numerics, norm)
             for i in range(len(probed))]
    layers = [LayerProbe(name=layer.name,
                         chunk_correlation=_median([f.chunk_correlation[i] for f in found]),
                         mean_abs_preactivation=statistics.median(
                             f.mean_abs_preactivation[i] for f in found))
              for i, layer in enumerate(arch.layers)]
    distinct = [f.distinct_actions for f in found if f.distinct_actions is not None]
    ratios = [f.output_ratio for f in found if math.isfinite(f.output_ratio)]
    return InitialPolicies(
        policies=len(found), observations=count, chunk_size=chunk, layers=layers,
        single_action=sum(d == 1 for d in distinct) if distinct else None,
        distinct_actions=statistics.median(distinct) if distinct else None,
        output_ratio=statistics.median(ratios) if ratios else None,
        mutation_steps=mutation_steps(evaluator, genomes, run_seed))


def mutation_steps(evaluator: Evaluator, genomes: list[Genome], run_seed: int
                   ) -> MutationSteps | None:
    """Mutate each of the first ``STEP_CHILDREN`` genomes once per target, with the sigma the
    run's algorithm would give it (``target_sigmas``), decode parent and child as a worker
    does, and measure each weight layer's relative step; the DNE-equivalent adds sigma * N(0,
    I) to the parent's policy weights themselves. None for random search (it never mutates)."""
    config, encoding = evaluator.config, evaluator.encoding
    if config.algorithm == "rs":
        return None
    arch = encoding.architecture
    parents = genomes[:STEP_CHILDREN]
    dne_sigma = config.es.sigma if config.algorithm == "es" else config.sigma
    generator = torch.Generator(device="cpu")
    per_kind: dict[str, list[list[float]]] = {"dne": []}
    used: dict[str, list[float]] = {}
    for i, parent in enumerate(parents):
        sigmas = target_sigmas(config, encoding, parent.init_seed)
        children = [parent.mutate(derive_seed(run_seed, PURPOSE_DIAGNOSTICS, i, t), sigma,
                                  target)
                    for t, (target, sigma) in enumerate(sigmas.items())]
        params = evaluator.decoder.policy_params([parent, *children])
        if config.encoding != "hyper":  # the child is a DNE mutation
            per_kind["dne"].append(layer_steps(arch, params[0], params[1]))
            continue
        noise = torch.randn(arch.num_params, dtype=torch.float32, generator=generator
                            .manual_seed(derive_seed(run_seed, PURPOSE_DIAGNOSTICS, i, 1 << 20)))
        per_kind["dne"].append(layer_steps(arch, params[0], params[0] + noise * dne_sigma))
        for (target, sigma), row in zip(sigmas.items(), params[1:], strict=True):
            per_kind.setdefault(target, []).append(layer_steps(arch, params[0], row))
            used.setdefault(target, []).append(sigma)
    medians = {kind: [statistics.median(steps[i] for steps in rows)
                      for i in range(len(arch.layers))] for kind, rows in per_kind.items()}
    layers = [LayerStep(name=layer.name, **{kind: values[i] for kind, values in medians.items()})
              for i, layer in enumerate(arch.layers)]
    median = {kind: statistics.median(values) for kind, values in medians.items()}
    return MutationSteps(
        children=len(parents), sigma=dne_sigma,
        sigmas={t: statistics.median(v) for t, v in used.items()} or {"theta": dne_sigma},
        layers=layers, median=median,
        ratio={t: median[t] / median["dne"] for t in used if median["dne"] > 0})
