"""One numeric profile for every process that evaluates genomes, so results match across machines.

torch dispatches its CPU kernels by instruction set (AVX-512 where present), and MKL and oneDNN
pick their own: the same matrix product then rounds differently on two x86-64 machines, and
that is enough to flip an argmax and change an episode's return. Pinning all three to AVX2,
which every x86-64 server of the last decade has, makes decoding, the batched forward and so
every recorded return identical on all of them (measured here: ~15-25% slower matmuls on an
AVX-512 machine). The variables are read when torch loads, so this runs on ``import worker``,
before anything imports torch. ``HNE_NUMERICS=native`` opts out, for speed over reproducibility.

MKL honours ``MKL_CBWR=AVX2`` on Intel CPUs only: on an AMD CPU it runs its AUTO branch
(Intel's oneMKL developer guide, "Getting Started with Conditional Numerical Reproducibility"),
and an HNE genome decoded on an AMD EPYC gave other bits than on the Intel Xeon that wrote it
(tests/fixtures/elites/digests.json holds both). The CPU's vendor is therefore part of the
profile, and ``mkl_cbwr`` says which branch MKL really runs.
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


def cpu_vendor() -> str:
    """The CPU's vendor string (GenuineIntel, AuthenticAMD, ...), or the machine type where the
    system does not say."""
    try:
        with open("/proc/cpuinfo", encoding="ascii", errors="replace") as cpuinfo:
            for line in cpuinfo:
                if line.startswith("vendor_id"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    import platform

    return platform.processor() or platform.machine()


def numerics_profile() -> dict[str, str]:
    """What this process's results depend on besides the genome: recorded with every elite.
    Compare two with ``profile_differences``: documents written before ``cpu_vendor`` existed
    lack it."""
    import torch

    vendor = cpu_vendor()
    cbwr = os.environ.get("MKL_CBWR", "native")
    if cbwr not in ("native", "AUTO", "COMPATIBLE") and vendor != "GenuineIntel":
        cbwr = f"AUTO ({cbwr} is for Intel CPUs only)"
    return {
        "torch": torch.__version__,
        "cpu_capability": torch.backends.cpu.get_cpu_capability(),
        "mkl_cbwr": cbwr,
        "onednn_max_cpu_isa": os.environ.get("ONEDNN_MAX_CPU_ISA", "native"),
        "cpu_vendor": vendor,
    }


def profile_differences(recorded: dict[str, str], here: dict[str, str]) -> dict[str, tuple]:
    """The entries in which two profiles differ, as (recorded, here); keys only one of them
    has (a document from before the key existed) are not a difference."""
    return {key: (value, here[key]) for key, value in recorded.items()
            if key in here and here[key] != value}
