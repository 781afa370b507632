"""Mutation power measured where it acts: the policy's weights.

One GA mutation of sigma moves a direct (DNE) layer by ``sigma / init_std`` of its norm (the
layer's weights are ``init_std * N(0, I)``). The same sigma on an HNE genome moves the
*generated* layers by a different amount, set by how H's weights (~0.1-0.5) and the z vectors
(1.0) happen to be scaled: measured on the LunarLander MLP at sigma 0.02, an H-mutation moved
the policy 0.45x as far as a DNE mutation and a z-mutation 0.13x (docs/RESULTS.md, issue #30).
A comparison at one sigma is then tilted by the parameterisation, not decided by the method.

``hyper.mutation_scale = 'policy'`` fixes that: for each target (H, z) of a lineage, the sigma
whose mutation moves the generated weight layers by the same median relative step
``||dW|| / ||W||`` as a DNE mutation of ``sigma`` moves the direct ones. It is derived once per
lineage from its initial genome, as the auto layer scales are (``hyper.py``): a few probe
mutations of seeds named by the init seed, a fixed number of multiplicative corrections (the
step is linear in sigma for a z-mutation of the linear form and close to it otherwise), and the
result rounded to four significant digits so that a last-bit difference of another machine's
BLAS cannot change it. The sigma used is written into every mutation of the seed list, so a
genome never needs this module to decode; 'absolute' (every run before this field) uses
sigma as given. The same figures are the run's diagnostic (``steps``).

Why the median over layers: it is the figure the issue measured, and a mean would be led by the
output layer, whose few weights give it the largest and noisiest step.
"""

from __future__ import annotations

import statistics
from collections import OrderedDict

import torch

from .architecture import PolicyArchitecture
from .config import RunConfig
from .seeding import derive_seed

PURPOSE_STEP_PROBE = "step-probe"  # the probe mutations a lineage's sigmas are measured with
PROBES = 8
CORRECTIONS = 3
SIGNIFICANT_DIGITS = 4
# A derived sigma stays within this factor of the run's sigma (a degenerate H cannot blow it up).
MAX_FACTOR = 1000.0
CACHE_ENTRIES = 1024
_cache: OrderedDict[tuple, dict[str, float]] = OrderedDict()


def dne_layer_steps(architecture: PolicyArchitecture, sigma: float) -> list[float]:
    """The expected relative step of each weight layer under one DNE mutation of ``sigma``."""
    return [sigma / layer.init_std for layer in architecture.layers]


def dne_step(architecture: PolicyArchitecture, sigma: float) -> float:
    """The median over weight layers of ``dne_layer_steps``: what the HNE targets match."""
    return statistics.median(dne_layer_steps(architecture, sigma))


def layer_steps(architecture: PolicyArchitecture, before: torch.Tensor,
                after: torch.Tensor) -> list[float]:
    """``||W' - W|| / ||W||`` of each weight layer between two flat policy vectors."""
    steps = []
    for w0, b0, _ in architecture.offsets():
        base = before[w0:b0].double()
        norm = float(torch.linalg.vector_norm(base))
        moved = float(torch.linalg.vector_norm(after[w0:b0].double() - base))
        steps.append(moved / norm if norm > 0 else 0.0)
    return steps


def probe_steps(encoding, vector: torch.Tensor, scales: torch.Tensor, target: str,
                sigma: float, seeds: list[int]) -> list[list[float]]:
    """Per probe seed, the relative step of every weight layer when ``sigma * N(0, I)`` of that
    seed is added to the ``target`` part of ``vector`` (as a mutation of that seed would)."""
    part = encoding.targets[target]
    generator = torch.Generator(device="cpu")
    rows = [vector]
    for seed in seeds:
        noise = torch.randn(part.stop - part.start, generator=generator.manual_seed(seed),
                            dtype=torch.float32).mul_(sigma)
        child = vector.clone()
        child[part].add_(noise)
        rows.append(child)
    params = encoding.policy_params(torch.stack(rows), scales.expand(len(rows), -1))
    return [layer_steps(encoding.architecture, params[0], params[i])
            for i in range(1, len(rows))]


def _median_step(encoding, vector, scales, target, sigma, seeds) -> float:
    return statistics.fmean(statistics.median(steps) for steps in
                            probe_steps(encoding, vector, scales, target, sigma, seeds))


def _round(value: float) -> float:
    return float(f"{value:.{SIGNIFICANT_DIGITS}g}")


def policy_sigmas(encoding, init_seed: int, sigma: float) -> dict[str, float]:
    """Each target's sigma for the lineage of ``init_seed``: its median relative step over the
    generated weight layers equals a DNE mutation's of ``sigma`` (a pure function, memoised)."""
    key = (encoding.architecture, encoding.config.model_dump_json(), init_seed, sigma)
    found = _cache.get(key)
    if found is not None:
        _cache.move_to_end(key)
        return found
    vector = encoding.init_vector(torch.Generator(device="cpu").manual_seed(init_seed))
    scales = encoding.init_scales(vector)
    wanted = dne_step(encoding.architecture, sigma)
    found = {}
    for index, target in enumerate(encoding.targets):
        seeds = [derive_seed(init_seed, PURPOSE_STEP_PROBE, index, k) for k in range(PROBES)]
        value = sigma
        for _ in range(CORRECTIONS):
            measured = _median_step(encoding, vector, scales, target, value, seeds)
            if measured <= 0:
                break
            value = min(max(value * wanted / measured, sigma / MAX_FACTOR), sigma * MAX_FACTOR)
        found[target] = _round(value)
    _cache[key] = found
    if len(_cache) > CACHE_ENTRIES:
        _cache.popitem(last=False)
    return found


def target_sigmas(config: RunConfig, encoding, init_seed: int) -> dict[str, float]:
    """The sigma a mutation (GA) or a perturbation (ES) of the lineage of ``init_seed`` gets on
    each target: the run's sigma (es.sigma for ES) as given, or under HNE the one measured in
    the policy's terms; a GA run's explicit hyper.sigma_h / sigma_z win over both."""
    es = config.algorithm == "es"
    sigma = config.es.sigma if es else config.sigma
    if config.encoding != "hyper":
        return dict.fromkeys(encoding.targets, sigma)
    hyper = config.hyper
    found = policy_sigmas(encoding, init_seed, sigma) if hyper.mutation_scale == "policy" \
        else dict.fromkeys(encoding.targets, sigma)
    if not es:
        from .hyper import TARGET_H, TARGET_Z

        for target, explicit in ((TARGET_H, hyper.sigma_h), (TARGET_Z, hyper.sigma_z)):
            if explicit is not None:
                found = {**found, target: explicit}
    return found
