"""One numeric profile for every process that evaluates genomes, so results match across machines.

torch dispatches its CPU kernels by instruction set (AVX-512 where present), and MKL and oneDNN
pick their own: the same matrix product then rounds differently on two x86-64 machines, and
that is enough to flip an argmax and change an episode's return. Pinning all three to AVX2,
which every x86-64 server of the last decade has, makes decoding, the batched forward and so
every recorded return identical on all of them (measured here: ~15-25% slower matmuls on an
AVX-512 machine). The variables are read when torch loads, so this runs on ``import worker``,
before anything imports torch. ``HNE_NUMERICS=native`` opts out, for speed over reproducibility.
"""

from __future__ import annotations

import os

PINNED_CPU_KERNELS = {
    "ATEN_CPU_CAPABILITY": "avx2",  # torch's own vectorised kernels
    "MKL_CBWR": "AVX2",  # MKL's conditional numerical reproducibility (matmuls)
    "ONEDNN_MAX_CPU_ISA": "AVX2",  # oneDNN (convolutions)
}


def pin_cpu_kernels() -> None:
    """Set the profile unless the user chose otherwise; no effect once torch has loaded."""
    if os.environ.get("HNE_NUMERICS", "pinned") == "native":
        return
    for name, value in PINNED_CPU_KERNELS.items():
        os.environ.setdefault(name, value)


def numerics_profile() -> dict[str, str]:
    """What this process's results depend on besides the genome: recorded with every elite."""
    import torch

    return {
        "torch": torch.__version__,
        "cpu_capability": torch.backends.cpu.get_cpu_capability(),
        "mkl_cbwr": os.environ.get("MKL_CBWR", "native"),
        "onednn_max_cpu_isa": os.environ.get("ONEDNN_MAX_CPU_ISA", "native"),
    }
