"""One numeric profile for every process that evaluates genomes, so results match across machines.

torch dispatches its CPU kernels by instruction set (AVX-512 where present), and MKL and oneDNN
pick their own: the same matrix product then rounds differently on two x86-64 machines, and
that is enough to flip an argmax and change an episode's return. Pinning all three to AVX2,
which every x86-64 server of the last decade has, makes decoding, the batched forward and so
every recorded return identical on all of them (measured here: ~15-25% slower matmuls on an
AVX-512 machine). The variables are read when torch loads, so this runs on ``import worker``,
before anything imports torch. ``HNE_NUMERICS=native`` opts out, for speed over reproducibility.

``HNE_NUMERICS=bf16`` is the one other profile: AVX-512 for torch and MKL and oneDNN up to AMX,
the opt-in fast profile of runs whose ``numerics`` is ``bf16`` (the Nature-DQN's forward in
bfloat16 on AMX's tile units, 1.5x faster here). Its results belong to CPUs with AMX, so a
process runs one profile or the other, never both: a bf16 worker takes jobs from its own queue
(``backend.queue.queue_name``) and refuses every other run (``check_process``), and a pinned one
cannot run bf16 at all (the engine refuses: oneDNN capped at AVX2 has no AMX kernels).

MKL honours ``MKL_CBWR=AVX2`` on Intel CPUs only: on an AMD CPU it runs its AUTO branch
(Intel's oneMKL developer guide, "Getting Started with Conditional Numerical Reproducibility"),
and an HNE genome decoded on an AMD EPYC gave other bits than on the Intel Xeon that wrote it
(tests/fixtures/elites/digests.json holds both). The CPU's vendor is therefore part of the
profile, and ``mkl_cbwr`` says which branch MKL really runs.

Within one vendor the model can matter too: HNE's factored forward (worker/evolution/
factored.py) gave the same bits on AMD EPYC families 23 and 25 (Zen, Zen 3: AVX2 only) and other
bits on family 26 (Zen 5, with AVX-512), all under the same pinned profile, and MKL names its
branch AUTO on each (``mkl_serv_cbwr_get_auto_branch``), so the profile cannot tell them apart.
Every committed elite and the studies' elites replayed identically on all three
(tests/fixtures/factored_forward.json keeps a digest per model). ``cpu_model`` records the
model with every result, so that a replay on another model says its returns may differ.
"""

from __future__ import annotations

import os
import sys

PROFILE_ENV = "HNE_NUMERICS"
PINNED_CPU_KERNELS = {
    "ATEN_CPU_CAPABILITY": "avx2",  # torch's own vectorised kernels
    "MKL_CBWR": "AVX2",  # MKL's conditional numerical reproducibility (matmuls)
    "ONEDNN_MAX_CPU_ISA": "AVX2",  # oneDNN (convolutions)
}
BF16_CPU_KERNELS = {
    "ATEN_CPU_CAPABILITY": "avx512",
    "MKL_CBWR": "AVX512",  # every CPU with AMX is an Intel one: MKL honours it there
    "ONEDNN_MAX_CPU_ISA": "AVX512_CORE_AMX",  # bfloat16 convolutions and products on AMX
}
PROCESS_PROFILES = ("pinned", "bf16", "native")


def process_kernels(profile: str) -> dict[str, str]:
    """The kernel variables of a process profile (none for ``native``). On a CPU without AMX
    the bf16 profile keeps ATen and MKL at AVX2: torch takes ATEN_CPU_CAPABILITY at its word,
    and AVX-512 code on a CPU without it would die of an illegal instruction before the
    engine could refuse the profile (``policies.require_bf16``) with a message."""
    if profile == "bf16":
        if cpu_has_amx():
            return dict(BF16_CPU_KERNELS)
        return {**PINNED_CPU_KERNELS, "ONEDNN_MAX_CPU_ISA": BF16_CPU_KERNELS["ONEDNN_MAX_CPU_ISA"]}
    return dict(PINNED_CPU_KERNELS) if profile == "pinned" else {}


def process_profile() -> str:
    """This process's profile: ``pinned`` (the default, any other value too), ``bf16`` or
    ``native``."""
    profile = os.environ.get(PROFILE_ENV, "pinned")
    return profile if profile in PROCESS_PROFILES else "pinned"


def pin_cpu_kernels() -> None:
    """Set the profile unless the user chose otherwise; no effect once torch has loaded."""
    for name, value in process_kernels(process_profile()).items():
        os.environ.setdefault(name, value)


def profile_environment(profile: str) -> dict[str, str]:
    """This process's environment with ``profile`` in force: for a child process, whose kernel
    variables must be the profile's even where this process set the pinned ones."""
    return {**os.environ, PROFILE_ENV: profile, **process_kernels(profile)}


def use_process_profile(profile: str) -> None:
    """Switch this process to ``profile`` (``hne worker --numerics bf16``): possible only
    before torch loads, when its kernels are chosen."""
    if profile == process_profile():
        return
    if "torch" in sys.modules:
        raise RuntimeError(f"numerics profile {profile!r}: torch is loaded already, so its "
                           "kernels are chosen; set HNE_NUMERICS before the process starts")
    os.environ.update(profile_environment(profile))


def process_mismatch(numerics: str) -> str | None:
    """The profile a process must be restarted under to evaluate a run of this ``numerics``
    (None: this one will do; a ``native`` process is left as the user chose it)."""
    profile, wanted = process_profile(), profile_for(numerics)
    return None if profile in (wanted, "native") else wanted


def cpu_has_amx() -> bool:
    """Whether the CPU has AMX's bfloat16 tiles (Linux's flags; read without loading torch)."""
    return {"amx_bf16", "amx_tile"} <= set((_cpuinfo("flags") or "").split())


def profile_for(numerics: str) -> str:
    """The process profile that evaluates a run of this ``RunConfig.numerics``."""
    return "bf16" if numerics == "bf16" else "pinned"


def check_process(numerics: str) -> None:
    """Refuse to evaluate a run of this ``numerics`` in a process of the other profile: a bf16
    process's fp32 returns would be AVX-512's, not the portable profile's. (The engine itself
    refuses bf16 where oneDNN has no AMX kernels: ``policies.require_bf16``.)"""
    if numerics != "bf16" and process_profile() == "bf16":
        from worker.evolution.exceptions import NumericsUnavailableError

        raise NumericsUnavailableError(
            f"numerics: this process runs the bf16 profile ({PROFILE_ENV}=bf16), whose "
            f"{numerics!r} returns would differ from the portable profile's; run it in a "
            "worker started without --numerics bf16")


def _cpuinfo(key: str) -> str | None:
    """The first ``key : value`` line's value in /proc/cpuinfo (None where there is none)."""
    try:
        with open("/proc/cpuinfo", encoding="ascii", errors="replace") as cpuinfo:
            for line in cpuinfo:
                if line.startswith(key):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return None


def cpu_vendor() -> str:
    """The CPU's vendor string (GenuineIntel, AuthenticAMD, ...), or the machine type where the
    system does not say."""
    vendor = _cpuinfo("vendor_id")
    if vendor is not None:
        return vendor
    import platform

    return platform.processor() or platform.machine()


def cpu_model() -> str:
    """The CPU's family and model as Linux numbers them (``family 26 model 2``), or the
    machine type where the system does not say."""
    family, model = _cpuinfo("cpu family"), _cpuinfo("model\t")
    if family is None or model is None:
        import platform

        return platform.machine()
    return f"family {family} model {model}"


def numerics_profile() -> dict[str, str]:
    """What this process's results depend on besides the genome: recorded with every elite.
    Compare two with ``profile_differences``: documents written before ``cpu_vendor`` or
    ``cpu_model`` existed lack them."""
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
        "cpu_model": cpu_model(),
    }


def profile_differences(recorded: dict[str, str], here: dict[str, str]) -> dict[str, tuple]:
    """The entries in which two profiles differ, as (recorded, here); keys only one of them
    has (a document from before the key existed) are not a difference."""
    return {key: (value, here[key]) for key, value in recorded.items()
            if key in here and here[key] != value}
