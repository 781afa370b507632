import json
import subprocess
import sys

import pytest


def _capability(code: str, env_extra: dict[str, str] | None = None) -> str:
    import os

    env = {k: v for k, v in os.environ.items()
           if k not in ("ATEN_CPU_CAPABILITY", "MKL_CBWR", "ONEDNN_MAX_CPU_ISA")}
    env.update(env_extra or {})
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                          check=True, timeout=120)
    return done.stdout.strip()


def test_importing_worker_pins_torch_cpu_kernels_to_avx2():
    code = ("import worker, torch, os; from worker.numerics import numerics_profile; "
            "p = numerics_profile(); print(p['cpu_capability'], os.environ['MKL_CBWR'])")
    assert _capability(code) == "AVX2 AVX2"


def test_the_profile_names_the_cpu_vendor_and_the_mkl_branch_that_really_runs():
    from worker.numerics import cpu_vendor, numerics_profile

    profile = numerics_profile()
    assert profile["cpu_vendor"] == cpu_vendor() != ""
    intel = profile["cpu_vendor"] == "GenuineIntel"
    assert profile["mkl_cbwr"] == ("AVX2" if intel else "AUTO (AVX2 is for Intel CPUs only)")


def test_the_profile_names_the_cpu_model_as_linux_numbers_it():
    from worker.numerics import cpu_model, numerics_profile

    with open("/proc/cpuinfo", encoding="ascii", errors="replace") as cpuinfo:
        lines = [line.split(":", 1) for line in cpuinfo if ":" in line]
    first = {}
    for key, value in lines:
        first.setdefault(key.strip(), value.strip())
    assert cpu_model() == f"family {first['cpu family']} model {first['model']}"
    assert numerics_profile()["cpu_model"] == cpu_model()


def test_profiles_differ_only_in_keys_both_record():
    from worker.numerics import profile_differences

    old = {"torch": "2.13.0+cpu", "mkl_cbwr": "AVX2"}  # written before cpu_vendor existed
    here = {"torch": "2.13.0+cpu", "mkl_cbwr": "AUTO (AVX2 is for Intel CPUs only)",
            "cpu_vendor": "AuthenticAMD"}
    assert profile_differences(old, here) == {
        "mkl_cbwr": ("AVX2", "AUTO (AVX2 is for Intel CPUs only)")}
    assert profile_differences(here, here) == {}


def test_this_test_process_runs_with_the_pinned_profile():
    import torch

    assert torch.backends.cpu.get_cpu_capability() == "AVX2"


def test_native_numerics_can_be_chosen_explicitly():
    code = "import worker, os; print(os.environ.get('MKL_CBWR', 'unset'))"
    assert _capability(code, {"HNE_NUMERICS": "native"}) == "unset"


def test_the_bf16_profile_lets_onednn_use_amx_and_is_recorded_as_such():
    from worker.numerics import cpu_has_amx

    code = ("import worker, torch, json; from worker.numerics import numerics_profile; "
            "print(json.dumps([numerics_profile(), "
            "torch.ops.mkldnn._is_mkldnn_bf16_supported()]))")
    profile, bf16 = json.loads(_capability(code, {"HNE_NUMERICS": "bf16"}))
    assert profile["onednn_max_cpu_isa"] == "AVX512_CORE_AMX"
    pinned, pinned_bf16 = json.loads(_capability(code))
    assert pinned["onednn_max_cpu_isa"] == "AVX2" and not pinned_bf16
    if cpu_has_amx():
        assert bf16 and profile["cpu_capability"] == "AVX512"


def test_a_process_runs_one_profile_refusing_the_others_runs(monkeypatch):
    from worker.evolution.exceptions import NumericsUnavailableError
    from worker.numerics import check_process, process_mismatch

    assert process_mismatch("fp32") is None and process_mismatch("legacy") is None
    assert process_mismatch("bf16") == "bf16"  # `hne evolve` reruns itself under it
    check_process("fp32")
    monkeypatch.setenv("HNE_NUMERICS", "bf16")
    assert process_mismatch("bf16") is None and process_mismatch("fp32") == "pinned"
    with pytest.raises(NumericsUnavailableError, match="without --numerics bf16"):
        check_process("fp32")
    monkeypatch.setenv("HNE_NUMERICS", "native")  # the user's choice, left alone
    assert process_mismatch("bf16") is None and process_mismatch("fp32") is None


def test_a_process_cannot_change_profile_once_torch_has_loaded():
    import os

    import torch  # noqa: F401

    from worker.numerics import use_process_profile

    before = dict(os.environ)
    with pytest.raises(RuntimeError, match="torch is loaded already"):
        use_process_profile("bf16")
    assert dict(os.environ) == before
